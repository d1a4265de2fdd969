"""Columnar results: a run's signals and a sweep's table as Parquet files (pyarrow), read back whole or by run
and by column.

Parquet, not HDF5: each run is a file of its own, written by whichever worker ran it (a Dask worker sharing no
files with its client, a process killed mid-sweep) and renamed into place when complete, so there is no one
file that many writers must lock and that a crash can leave unreadable; a folder of them is one dataset that
pyarrow (and pandas, Polars, DuckDB, Spark) reads in one call, only the columns asked for. Compression is per
column (zstd over byte-stream-split floats); float32 is a type of the file, not a cast on reading.

A run's file holds `run` (its index in the sweep, -1 for a lone run), `time` (always float64: a float32 time
of 9.999 s is 0.5 us off, which would move a reaching time), and the signals at the chosen precision; the
units, whether the run completed and its error travel in the file's metadata.
"""
import csv
import json
from pathlib import Path

import numpy as np

from .files import atomic_open
from .master import CosimError, Results

FORMATS = ("csv", "parquet")
PRECISIONS = ("float64", "float32")
SUFFIX = ".parquet"
TABLE_CSV, TABLE_PARQUET = "table.csv", "table.parquet"   # a sweep's table, as it grows and when it ends
_META = b"hydraulic_vsc"
WHOLE = (np.dtype(np.int64), np.dtype(np.uint64))   # the columns Results holds exactly (FMI 3.0's Int64, UInt64)


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise CosimError("Parquet results need pyarrow: pip install pyarrow") from None
    return pyarrow


def run_table(results, precision="float64", columns=None, run=-1):
    """A pyarrow Table of a run: run, time, and `columns` (default every recorded one) at `precision`."""
    pa = _pyarrow()
    if precision not in PRECISIONS:
        raise CosimError(f"precision must be one of {', '.join(PRECISIONS)} (got {precision!r})")
    names = list(results.columns) if columns is None else list(columns)
    missing = [c for c in names if c not in results.columns]
    if missing:
        raise CosimError(f"no signal {', '.join(missing)} in the run (have {', '.join(results.columns)})")
    n = len(results.time)
    arrays = [pa.array(np.full(n, run, dtype=np.int64)), pa.array(np.asarray(results.time, dtype=np.float64))]
    # Int64 and UInt64 columns (np.int64, np.uint64) keep their type at any precision: a float would round them
    values = [np.asarray(results.columns[c]) for c in names]
    values = [v if v.dtype in WHOLE else v.astype(precision) for v in values]
    arrays += [pa.array(v) for v in values]
    meta = {"units": {c: results.units.get(c) for c in names}, "complete": bool(results.complete),
            "error": results.error, "stopped": results.stopped}
    fields = [("run", pa.int64()), ("time", pa.float64())] + [(c, a.type) for c, a in zip(names, arrays[2:])]
    schema = pa.schema(fields, metadata={_META: json.dumps(meta).encode()})
    return pa.Table.from_arrays(arrays, schema=schema)


def write_run(results, path, precision="float64", columns=None, run=-1):
    """Write a run's results (`columns`, default all) as a Parquet file, atomically; return its path."""
    pa = _pyarrow()
    import pyarrow.parquet as pq
    table = run_table(results, precision, columns, run)
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    with atomic_open(path, "wb") as f:
        pq.write_table(table, f, compression="zstd", use_byte_stream_split=floats, use_dictionary=["run"],
                       row_group_size=max(1, table.num_rows))
    return Path(path)


def _read(path, what, read):
    path = Path(path)
    if not path.is_file():   # a device or a FIFO would be read for ever
        raise CosimError(f"cannot read {what} {path}: not a file")
    _pyarrow()
    import pyarrow
    try:
        return read(str(path))
    except (OSError, pyarrow.ArrowException) as e:
        raise CosimError(f"cannot read {what} {path}: {' '.join(str(e).split())}") from None


def read_run(path):
    """Results from a run's Parquet file (write_run), float32 columns widened to float64, Int64 and UInt64 ones
    as they are."""
    import pyarrow.parquet as pq
    table = _read(path, "results", pq.read_table)
    raw = (table.schema.metadata or {}).get(_META)
    if raw is None or table.column_names[:2] != ["run", "time"]:
        raise CosimError(f"{path} is not a result file of this tool (run, time, then INSTANCE.VARIABLE columns)")
    meta = json.loads(raw)
    columns = {c: _widened(table.column(c).to_numpy()) for c in table.column_names[2:]}
    stopped = meta.get("stopped")
    return Results(table.column("time").to_numpy(), columns, meta["complete"], meta["error"],
                   units=meta["units"], stopped=tuple(stopped) if stopped else None)


def _widened(values):
    return values if values.dtype in WHOLE else values.astype(np.float64)


def read_results(path):
    """A run's results from its file, CSV or Parquet by the file's name."""
    from . import api
    return read_run(path) if str(path).endswith(SUFFIX) else api.read_csv(path)


TABLE_BATCH = 8192   # rows of a sweep table converted at a time (one row group each): memory bounded by it


def _kinds(rows, fields):
    """{field: the pyarrow type of its column} over every row: `run` whole numbers; a column whose values
    present are all booleans bool, all numbers (or none present) float64, else text."""
    pa = _pyarrow()
    seen = {f: [False, True, True] for f in fields}   # any present, all booleans, all numbers
    for row in rows:
        for f, s in seen.items():
            v = row.get(f)
            if v is not None:
                is_bool = isinstance(v, bool)
                s[0], s[1], s[2] = True, s[1] and is_bool, s[2] and not is_bool and isinstance(v, (int, float))
    return {f: pa.int64() if f == "run" else pa.bool_() if present and booleans else pa.float64() if numbers
            else pa.string() for f, (present, booleans, numbers) in seen.items()}


def _column(values, kind):
    """A table column of the pyarrow type `kind` (_kinds)."""
    pa = _pyarrow()
    if kind == pa.int64():
        return pa.array([int(v) for v in values], kind)
    if kind == pa.float64():
        return pa.array([None if v is None else float(v) for v in values], kind)
    if kind == pa.string():
        return pa.array([None if v is None else str(v) for v in values], kind)
    return pa.array(values, kind)


def write_table(rows, fields, path):
    """A sweep's table (one row a run, the columns `fields`) as a Parquet file, atomically. rows: a list, or
    anything iterable twice (TableRows reads a CSV table each time): the first pass decides the
    columns' types, the second converts TABLE_BATCH rows at a time, so a table of 10^6 runs is never whole in
    memory."""
    pa = _pyarrow()
    import pyarrow.parquet as pq
    if iter(rows) is rows:   # an iterator would be used up by the first pass, leaving an empty table
        raise TypeError("write_table needs rows it can iterate twice (a list, TableRows), not an iterator")
    kinds = _kinds(rows, fields)
    schema = pa.schema(list(kinds.items()))

    def batch(chunk):
        return pa.Table.from_arrays([_column([r.get(f) for r in chunk], kinds[f]) for f in fields], schema=schema)
    with atomic_open(path, "wb") as f, pq.ParquetWriter(f, schema, compression="zstd") as out:
        chunk = []
        for row in rows:
            chunk.append(row)
            if len(chunk) == TABLE_BATCH:
                out.write_table(batch(chunk))
                chunk = []
        if chunk:
            out.write_table(batch(chunk))
    return Path(path)


def table_rows(path):
    """The rows of a sweep table written by write_table, TABLE_BATCH at a time (a table of 10^6 runs is never
    whole in memory), as the CSV reader (sweep.read_table) gives them: numbers as floats (the run index too),
    empty and missing values as None."""
    import pyarrow
    import pyarrow.parquet as pq
    table = _read(path, "sweep table", pq.ParquetFile)
    try:
        for batch in table.iter_batches(TABLE_BATCH):
            for row in batch.to_pylist():
                for k, v in row.items():
                    if isinstance(v, int) and not isinstance(v, bool):
                        row[k] = float(v)
                    elif v == "":
                        row[k] = None
                yield row
    except (OSError, pyarrow.ArrowException) as e:
        raise CosimError(f"cannot read sweep table {path}: {' '.join(str(e).split())}") from None


def read_table(path):
    """The rows of a sweep table written by write_table (table_rows), in a list."""
    return list(table_rows(path))


def current_table(out_dir):
    """The path of out_dir's sweep table to read, or None if it has none: table.parquet, unless table.csv is
    newer (the CSV one grows as the runs end, the Parquet one is written when the sweep ends: a sweep killed
    before its end, or resumed and killed, has only the CSV one up to date)."""
    path, columnar = Path(out_dir) / TABLE_CSV, Path(out_dir) / TABLE_PARQUET
    if columnar.is_file() and (not path.is_file() or columnar.stat().st_mtime_ns >= path.stat().st_mtime_ns):
        return columnar
    return path if path.is_file() else None


def _present_table(out_dir):
    """current_table's path; CosimError if out_dir has no sweep table."""
    table = current_table(out_dir)
    if table is None:
        raise CosimError(f"{out_dir} holds no sweep table ({TABLE_CSV} or {TABLE_PARQUET})")
    return table


def _cell(text):
    """A CSV table's cell as read back: a number as a float, an empty cell None, else the text."""
    if text == "" or text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return text


class TableRows:
    """The rows of a sweep table as CSV (sweep.table.ResultWriter's), read from the file anew at each iteration,
    one row at a time, as table_rows gives the Parquet one's. A row cut short (a client killed as it wrote it)
    has only the cells it has: no `file`, so --resume runs it again."""

    def __init__(self, path):
        self.path = Path(path)

    def __iter__(self):
        try:
            with open(self.path, newline="") as f:
                cells = csv.reader(f)
                header = next(cells, [])
                for row in cells:
                    if row:   # not a blank line
                        yield {k: _cell(v) for k, v in zip(header, row)}
        except (OSError, UnicodeDecodeError, csv.Error) as e:
            raise CosimError(f"cannot read sweep table {self.path}: {' '.join(str(e).split())}") from None


def rows_of(table):
    """The rows of a sweep table, CSV or Parquet by its suffix, one at a time."""
    return table_rows(table) if Path(table).suffix == SUFFIX else TableRows(table)


def sweep_table(out_dir, columns=None, runs=None):
    """A sweep's table (current_table's, CSV or Parquet) as a pyarrow Table, in one call: `columns` limits its
    columns (run comes first always), `runs` its rows by run index. The whole answer of a sweep that kept the
    row only; `.to_pandas()` gives a DataFrame (with pandas installed)."""
    pa = _pyarrow()
    import pyarrow.compute as pc
    import pyarrow.csv
    import pyarrow.parquet as pq
    table = _present_table(out_dir)
    read = pq.read_table if table.suffix == SUFFIX else pyarrow.csv.read_csv
    whole = _read(table, "sweep table", read)
    names = whole.column_names if columns is None else ["run", *[c for c in columns if c != "run"]]
    unknown = [c for c in names if c not in whole.column_names]
    if unknown:
        raise CosimError(f"{table}: no column {', '.join(unknown)} (have {', '.join(whole.column_names)})")
    whole = whole.select(names)
    if runs is not None:
        wanted = pa.array([int(r) for r in runs], whole.schema.field("run").type)
        whole = whole.filter(pc.is_in(whole.column("run"), value_set=wanted))
    return whole


def read_sweep(out_dir, columns=None, runs=None, table=None):
    """Every kept run of a sweep in one pyarrow Table (run, time, then the signals), in the order of the runs:
    `columns` limits the signals, `runs` the run indices. `.to_pandas()` gives a DataFrame (with pandas
    installed). Only the runs its table (default current_table's; a path or a name in out_dir, CSV or Parquet
    by its suffix) lists as kept are read, so files of an earlier sweep in the folder are not mixed in."""
    pa = _pyarrow()
    import pyarrow.dataset as ds
    out_dir = Path(out_dir)
    table = out_dir / table if table is not None else _present_table(out_dir)
    wanted = None if runs is None else {int(r) for r in runs}
    listed = [(int(r["run"]), r["file"]) for r in rows_of(table) if r.get("file") and r.get("run") is not None]
    files = [(i, out_dir / file) for i, file in listed
             if str(file).endswith(SUFFIX) and (wanted is None or i in wanted)]
    if wanted is not None:
        missing = sorted(wanted - {i for i, _ in files})
        if missing:
            raise CosimError(f"{out_dir}: no signals kept for run(s) {', '.join(map(str, missing[:10]))}")
    if not files:
        raise CosimError(f"{out_dir}: the sweep kept its runs as CSV, which read_sweep does not read (one such file: "
                         f"read_results; sweep --keep all --format parquet for a sweep read_sweep reads)"
                         if listed else f"{out_dir}: the sweep kept no run's signals (sweep --keep INSTANCE.NAME,... "
                         f"or --keep all)")
    dataset = ds.dataset([str(p) for _, p in sorted(files)], format="parquet")
    names = None if columns is None else ["run", "time", *columns]
    if names is not None:
        unknown = [c for c in names if c not in dataset.schema.names]
        if unknown:
            raise CosimError(f"{out_dir}: no signal {', '.join(unknown)} in the kept runs "
                             f"(have {', '.join(dataset.schema.names[2:])})")
    try:
        return dataset.to_table(columns=names)
    except (OSError, pa.ArrowException) as e:
        raise CosimError(f"cannot read the runs of {out_dir}: {' '.join(str(e).split())}") from None


ALL = "all"
ROW = "row"


class Keep:
    """What a sweep keeps of each run besides its table row: nothing (`row`, the default), some signals, or
    every recorded column (`all`), as Parquet at a precision, or as CSV (every column, float64: the format of
    `run`'s result files).

    The row alone is the default: a Monte Carlo study's answer is its table of metrics, about 0.5 kB a run,
    where a run's signals are 0.2-0.7 MB of CSV (10^6 runs: 0.5 GB against 700 GB); the signals a user
    wants to look at are asked for by name."""

    def __init__(self, signals=ROW, format="parquet", precision="float64"):
        if format not in FORMATS:
            raise CosimError(f"format must be one of {', '.join(FORMATS)} (got {format!r})")
        if precision not in PRECISIONS:
            raise CosimError(f"precision must be one of {', '.join(PRECISIONS)} (got {precision!r})")
        if isinstance(signals, str) and signals not in (ROW, ALL):
            signals = [s.strip() for s in signals.split(",")]
        if not isinstance(signals, str):
            signals = tuple(signals)
            if not signals or not all(isinstance(s, str) and "." in s for s in signals):
                raise CosimError(f"keep: give row, all, or signals as INSTANCE.NAME,... (got {signals!r})")
        if format == "csv" and signals not in (ALL, ROW):
            raise CosimError("CSV result files hold every signal: keep all with format csv, or use parquet")
        if format == "csv" and precision != "float64":
            raise CosimError("precision applies to Parquet result files")
        self.signals, self.format, self.precision = signals, format, precision

    def with_signals(self, names):
        """This Keep with `names` kept too (nothing changes if it keeps all)."""
        if self.signals == ALL:
            return self
        if self.format == "csv":
            return Keep(ALL, self.format, self.precision)
        have = () if self.signals == ROW else self.signals
        return Keep(tuple(dict.fromkeys([*have, *names])), self.format, self.precision)

    @property
    def files(self):
        """Whether each run gets a result file."""
        return self.signals != ROW

    @property
    def suffix(self):
        return SUFFIX if self.format == "parquet" else ".csv"

    def select(self, results):
        """What is kept of a run's results (Results of the kept columns), or None: the row only, or a run
        that stopped before its first row. A sweep's worker sends only this to the sweep's process."""
        if not self.files or results is None or not len(results.time):
            return None
        names = list(results.columns) if self.signals == ALL else [c for c in self.signals if c in results.columns]
        return Results(results.time, {c: results.columns[c] for c in names}, results.complete, results.error,
                       units={c: results.units.get(c) for c in names}, stopped=results.stopped)

    def write(self, results, path, run):
        """Write what is kept of a run to `path` (its name without suffix); the file's path, or None if
        nothing is kept."""
        kept = self.select(results)
        if kept is None:
            return None
        path = Path(f"{path}{self.suffix}")
        if self.format == "csv":
            from . import api
            return api.write_csv(kept, path)
        return write_run(kept, path, self.precision, run=run)

    def __repr__(self):
        return f"Keep({self.signals!r}, {self.format!r}, {self.precision!r})"
