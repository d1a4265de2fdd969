"""Result files are written under a temporary name and renamed when complete, so a file under its final
name is never half-written."""
import csv
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .master import CosimError


def check_output_file(path, label):
    """CosimError (one line) unless a file can be written at `path`: its folder exists and takes a new file
    (tried: permissions alone do not tell, e.g. for root on a read-only mount), and `path` is not a folder."""
    path = Path(path)
    if path.is_dir():
        raise CosimError(f"{label} {path}: is a folder; give a file name")
    _writable(path.parent, label, path)


def check_output_folder(path, label, probe=True):
    """CosimError unless `path` is a folder, or can be made one (its first existing parent is a folder that
    takes a new file, tried with probe)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CosimError(f"{label} {path}: is a file, not a folder")
    existing = next(p for p in (path, *path.parents) if p.exists() or p == Path(p.anchor or "."))
    if probe:
        _writable(existing, label, path)


def _writable(folder, label, path):
    folder = Path(folder) if str(folder) else Path(".")
    if not folder.exists():
        raise CosimError(f"{label} {path}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise CosimError(f"{label} {path}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".hvsc-probe-", dir=folder)
    except OSError as e:
        raise CosimError(f"{label} {path}: cannot write in {folder} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(probe)


@contextmanager
def atomic_open(path, mode="w", **kwargs):
    """open() for writing to `path` via `.path.partial`; CosimError (one line) if it cannot be written."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise CosimError(f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


STOPPED = re.compile(r"# stopped by (.+) at t = (\S+) s$")


def stop_of(lines):
    """(instance, time) of a result file's '# stopped by INSTANCE at t = T s' line among `lines`, or None."""
    for line in lines:
        found = STOPPED.match(line.strip())
        if found:
            return found.group(1), float(found.group(2))
    return None


def csv_rows(table):
    """The rows of a 2-D float array as CSV text, each value as repr() gives it (the shortest text that reads back
    to the same float), as csv.writer writes them: one repr of the nested list, in C, is faster than the writer's
    row by row."""
    if not len(table):
        return ""
    text = repr(table.tolist())
    return text[2:-2].replace("], [", "\r\n").replace(", ", ",") + "\r\n"


class StreamingCSV:
    """A result CSV written as the run goes (a sink for CoSimulation.run): rows are appended to the
    `.NAME.partial` file and flushed; close() renames it to its final name, ending with a line
    '# incomplete: REASON' when the run stopped early. A process killed mid-run leaves only the
    `.partial` file, with the rows computed up to its last flush."""

    def __init__(self, path):
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.name}.partial")
        self.file = self.writer = None

    def _guard(self, action):
        try:
            action()
        except OSError as e:
            self.discard()
            raise CosimError(f"cannot write {self.path}: {e.strerror or e}") from None

    def start(self, names):
        def begin():
            self.file = open(self.tmp, "w", newline="")
            self.writer = csv.writer(self.file)
            self.writer.writerow(names)
            self.file.flush()
        self._guard(begin)

    def write(self, times, rows):
        def append():
            self.file.write(csv_rows(np.column_stack([times, rows])))
            self.file.flush()
        self._guard(append)

    def close(self, complete=True, reason="", note=""):
        """Give the file its final name (nothing happens if no row was ever written); `note`, e.g. the
        Results' stop_note, ends it as a line '# NOTE' (read_note reads it back)."""
        if self.file is None:
            return

        def finish():
            if note:
                self.file.write(f"# {note}\n")
            if not complete:
                self.file.write(f"# incomplete: {' '.join((reason or 'stopped early').split())}\n")
            self.file.close()
            self.file = None
            os.replace(self.tmp, self.path)
        self._guard(finish)

    def discard(self):
        if self.file is not None:
            self.file.close()
            self.file = None
        self.tmp.unlink(missing_ok=True)
