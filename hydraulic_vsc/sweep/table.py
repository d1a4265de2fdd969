"""Where a sweep's results go: each run's result file under runs/, and the table, one row a run, written as
the runs end.

The table grows on disk in run order: a row is appended and flushed as soon as every run before it is in,
so a sweep that is interrupted, or a client that is killed, keeps the rows of the runs that have finished
(rows that finished ahead of an earlier run still going wait in memory; the executor keeps them few, see
execution.AHEAD). One writer takes every run's row and columns, whichever executor ran it: another result
format plugs in by overriding write_run (the run's columns) or the table's start/append/finish.
"""
import csv
import heapq
import shutil
from pathlib import Path

from .. import store
from ..analysis import metrics
from ..master import CosimError

TABLE = store.TABLE_CSV
COLUMNAR = store.TABLE_PARQUET   # the same table as Parquet (hydraulic_vsc.store), written when the sweep ends
RUNS = "runs"
NOT_RUN = "not run"   # the status of a run that was interrupted: --resume runs it again


def not_run(index, why="interrupted"):
    """The row of a run that was not run (or not to its end): --resume runs it again."""
    return {"run": index, "status": NOT_RUN, "error": why}


def failed(task, why):
    """The row of a sweep task (index, scenario, parameters, point, ...) that failed outside its run's own
    code (its worker process died), with its settings."""
    return {"run": task[0], **task[3], "status": "failed", "error": why}


def run_status(results):
    """A finished run's status in the table: "ok", or "ok (stopped by INSTANCE at t = T s)" when an FMU
    asked to end the simulation (a normal end: FMI 2.0's fmi2Terminated, FMI 3.0's terminateSimulation)."""
    return f"ok ({results.stop_note()})" if results is not None and results.stopped else "ok"


def succeeded(status):
    """Whether a table's status is that of a run that finished (run_status)."""
    return status == "ok" or str(status).startswith("ok (")


def fields(axes):
    return ["run", *axes, "status", *metrics.NAMES, "error", "file"]


class ResultWriter:
    """add(row, results) as each run ends, in any order; close() when the sweep ends, however it ends.

    kept: the runs an earlier table recorded as done (--resume, Kept), their rows written again in their place.
    keep: what each run keeps besides its row, and in which format (store.Keep; default the row only)."""

    def __init__(self, out_dir, axes, kept=None, keep=None):
        self.keep = keep or store.Keep()
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / TABLE
        self.fields = fields(axes)
        self.waiting = {}                 # rows whose turn in the table has not come
        self.next = 0                     # the run whose row the table needs next
        self.written = 0
        self.file = self.writer = None
        self.kept = kept.take() if kept else iter(())   # before start: it may read the table start writes over
        self.kept_next = next(self.kept, None)            # (index, row) of the next of them
        self.start()
        self._drain()

    def write_run(self, index, results):
        """The run's result file, as kept; returns its path relative to out_dir ("" if nothing is kept)."""
        written = self.keep.write(results, self.out_dir / RUNS / f"run-{index:03d}", index)
        return "" if written is None else f"{RUNS}/{written.name}"

    def add(self, row, results=None):
        row["file"] = self.write_run(row["run"], results) if results is not None and len(results.time) else ""
        self.waiting[row["run"]] = row
        self._drain()

    def _drain(self):
        while True:
            if self.kept_next is not None and self.kept_next[0] == self.next:
                self.append(self.kept_next[1])
                self.kept_next = next(self.kept, None)
            elif self.next in self.waiting:
                self.append(self.waiting.pop(self.next))
            else:
                return
            self.next += 1

    def close(self):
        """Write the rows still waiting (those after a run that never ended) and the kept ones after them, in run
        order."""
        waiting, self.waiting = sorted(self.waiting.items()), {}
        kept = [self.kept_next] if self.kept_next is not None else []
        self.kept_next = None
        for _, row in heapq.merge(waiting, kept, self.kept, key=lambda item: item[0]):
            self.append(row)
        self.finish()
        store.write_table(store.TableRows(self.path), self.fields, self.out_dir / COLUMNAR)
        return self.path

    def start(self):
        try:
            self.file = open(self.path, "w", newline="")
        except OSError as e:
            raise CosimError(f"cannot write {self.path}: {e.strerror or e}") from None
        self.writer = csv.DictWriter(self.file, self.fields, restval="", extrasaction="ignore")
        self._guard(self.writer.writeheader)

    def append(self, row):
        self._guard(lambda: self.writer.writerow({k: ("" if v is None else v) for k, v in row.items()}))
        self.written += 1

    def finish(self):
        if self.file is not None:
            self.file.close()
            self.file = None

    def _guard(self, action):
        try:
            action()
            self.file.flush()   # a row on disk as soon as it is complete
        except OSError as e:
            raise CosimError(f"cannot write {self.path}: {e.strerror or e}") from None


def read_table(path):
    """The rows of a sweep table (CSV), numbers as floats and empty cells as None."""
    return list(store.TableRows(path))


class Kept:
    """The runs an earlier table in out_dir records as done (--resume): `len`, `in` by index, and take(), their
    rows in run order for the new table. The rows are read again from that table as the new one needs them, so
    a study of 10^6 runs holds a byte a run, not its rows, unless `hold` asks for them (held: {index: row}), or the
    table's runs are not in run order (not a table this tool wrote)."""

    def __init__(self, source, out_dir, points, keep, hold=False):
        self.source, self.out_dir, self.points, self.keep = source, out_dir, points, keep
        self.done, self.count = bytearray(len(points)), 0
        self.held = {} if hold else None
        last, ordered = -1, True
        for i, row in self._rows(source) if source is not None else ():
            ordered, last, self.count = ordered and i > last, i, self.count + 1 - self.done[i]
            self.done[i] = 1
            if self.held is not None:
                self.held[i] = row
        if not ordered and self.held is None:   # read again, held: the new table needs them in run order
            self.held = dict(self._rows(source))

    def __len__(self):
        return self.count

    def __contains__(self, index):
        return bool(self.done[index])

    def take(self):
        """The rows (index, row) in run order; where they are read from the CSV table, which the new table is
        written over, from a copy of it, removed once they are read."""
        if self.held is not None or self.source is None:
            return iter(sorted((self.held or {}).items()))   # a Kept of no table holds no rows
        if self.source.name != TABLE:
            rows = self._rows(self.source)
        else:
            copy = self.source.with_name(f".{TABLE}.resumed")
            try:
                shutil.copyfile(self.source, copy)
            except OSError as e:
                raise CosimError(f"cannot copy {self.source} to resume from it: {e.strerror or e}") from None
            rows = self._rows(copy, remove=True)
        return (item for item in rows if self.done[item[0]])   # those found first only: no run is also made

    def _rows(self, path, remove=False):
        """(index, row) of the table's rows that --resume keeps: done, with the same settings at the same index
        and, if this sweep keeps result files (keep), its file present in this sweep's format (a row cut short
        by a killed client has lost its file cell, store.TableRows, so it runs again)."""
        try:
            for row in store.rows_of(path):
                i = row.get("run")
                if not isinstance(i, float) or not i.is_integer() or not 0 <= i < len(self.points):
                    continue
                i, point = int(i), self.points[int(i)]
                same = all(same_setting(row.get(k), v) for k, v in point.items())
                file = row.get("file")
                present = bool(file) and str(file).endswith(self.keep.suffix) and (Path(self.out_dir) / file).is_file()
                if same and succeeded(row.get("status")) and (present or (not self.keep.files and "file" in row)):
                    yield i, {**row, "run": i, **point, "file": file if present else ""}
        finally:
            if remove:
                Path(path).unlink(missing_ok=True)


def done_before(out_dir, points, keep=None, hold=False):
    """The runs (Kept) that an earlier table in out_dir records as run with status ok (Kept._rows), none if it
    has no table. The table read is store.current_table's; a damaged Parquet one gives way to the CSV one, which
    holds the same rows."""
    keep = keep or store.Keep()
    path = store.current_table(out_dir)
    if path is None:
        return Kept(None, out_dir, points, keep, hold)
    try:
        return Kept(path, out_dir, points, keep, hold)
    except CosimError:
        if path.name != COLUMNAR or not (Path(out_dir) / TABLE).is_file():
            raise
        return Kept(Path(out_dir) / TABLE, out_dir, points, keep, hold)


def same_setting(recorded, value):
    """Whether a table's cell (a float, or text) records the setting `value`: --vary gives text ("2000"),
    which the table reads back as 2000.0."""
    if str(recorded) == str(value) or recorded == value:
        return True
    try:
        return float(recorded) == float(value)
    except (TypeError, ValueError):
        return False


def axes_of(rows):
    """The axis names of a sweep table's rows: the columns between "run" and "status"."""
    names = list(rows[0]) if rows else []
    return names[names.index("run") + 1:names.index("status")] if "status" in names else []
