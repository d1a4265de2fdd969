"""Result files are written under a temporary name and renamed when complete, so a file under its final
name is never half-written."""
import csv
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .master import CosimError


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
            self.writer.writerows(np.column_stack([times, rows]).tolist())
            self.file.flush()
        self._guard(append)

    def close(self, complete=True, reason=""):
        """Give the file its final name (nothing happens if no row was ever written)."""
        if self.file is None:
            return

        def finish():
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
