"""Parameter sweeps: the grid of runs of one scenario, on all cores or a Dask cluster, into one table of
settings and metrics.

The grid is the product of the scenario's "sweep" axes (or its list of points) and the axes given here,
which replace those of the same name. An axis is an FMU parameter "instance.name", or one of the run
options "step", "stop_time", "coupling". The table (one row a run: its settings, status, metrics, error,
result file) goes to table.csv, written as the runs end, and table.parquet; what a run keeps besides its row
(nothing by default; some signals; everything) to RUNS/run-NNN.parquet (or .csv); the settings the runs
share to sweep.json. A run that fails is recorded as failed with its error, and the others go on.

Runs go to worker processes, not threads: each FMU embeds a Python interpreter state of its own modules,
and the GIL would serialise threads anyway. The modules: points (the grid and its check), task (one run,
where it runs), execution (the loop over the runs, stopping), table (the writer of runs/ and the table),
remote (Dask clusters that share nothing with this machine), record (the shared settings --resume
checks).
"""
import csv
import os
from collections import Counter
from pathlib import Path

from .. import api, store
from ..master import CosimError, Interrupted, RunFailed
from ..reuse import reusable
from . import execution, record
from .points import RUN_OPTIONS, Points, check_points, draws, grid, split_point   # noqa: F401 (the sweep's API)
from .table import (COLUMNAR, NOT_RUN, RUNS, TABLE, Kept, ResultWriter, axes_of, done_before, read_table,   # noqa: F401
                    run_status, succeeded)


SHOWN = 20   # the rows not ok that a sweep returns with keep_rows=False


def run(scenario, vary=None, set=None, swap=None, out_dir="sweep", workers=None, build_dir="build",
        window=1.0, progress=None, names=None, scale=None, sample=0, seed=0, executor=None, resume=False,
        isolate=False, timeout=None, feedthrough=None, tolerance=None, dask=None, keep_rows=True,
        writer=ResultWriter, reuse="project", say=None, keep=None):
    """Run the grid; return (rows, path of the table). progress(done, total, row) is called after each run.

    workers: processes (default: all cores, at most one per run); 1 runs in this process.
    dask: a distributed.Client: the runs go to its cluster, whose workers need only this project installed
    (remote.py); the FMUs and the scenario's files travel to them, the results come back here.
    executor: a concurrent.futures-style executor to run on instead; its workers must see the FMUs' paths.
    resume: keep the runs that out_dir's table already records as done (same point, status ok), if out_dir's
    runs were made with the same settings (record.py; CosimError if not).
    isolate, timeout: as for api.run, in every run: an FMU that crashes or hangs fails its run, not the sweep.
    feedthrough, tolerance: as for api.run.
    keep_rows: False returns only the rows not ok, at most SHOWN of them (a large sweep's rows are in the table,
    see tally: a study of 10^6 runs that all fail holds no 10^6 rows).
    writer: the class that writes the runs and the table (table.ResultWriter's interface).
    reuse: "project" (default) resets the project's FMUs' instances between a worker's runs (fmi2Reset) instead
    of making new ones, "all" the other FMUs' too once a check finds a run after a reset equal to a fresh one
    (hydraulic_vsc.reuse), "none" makes every instance anew; say(message) tells of a check that failed.
    keep: what each run keeps besides its table row, in which format (store.Keep; default the row only); the
    table is written as table.csv (as the runs end) and table.parquet (when the sweep ends).
    """
    keep = keep or store.Keep()
    sc = api.load_scenario(scenario)
    points = grid(sc, vary, sample, seed)
    fmus = api.resolve_fmus(sc, swap, build_dir)
    sc = api.adjusted(sc, names, scale, feedthrough, tolerance)
    parameters = {**sc.parameters, **(set or {})}
    check_points(sc, fmus, parameters, points)
    check_signals(sc, fmus, keep)
    out_dir = _runs_folder(out_dir)
    shared = record.settings(sc, parameters, fmus, window, keep)
    kept = _resumed(resume, out_dir, points, keep, shared, keep_rows)
    isolation = dict(isolate=isolate, timeout=timeout)
    todo = len(points) - len(kept)
    first = next((split_point(point) for i, point in enumerate(points) if i not in kept), None)
    instances = reusable(sc, fmus, parameters, first, reuse, isolate or timeout is not None, say)
    tasks = ((i, sc, parameters, point, fmus, window, isolation, instances, keep) for i, point in enumerate(points)
             if i not in kept)
    backend = _backend(sc, fmus, dask, executor, workers, todo)
    rows, total, ended = [], len(points), [len(kept)]

    def each(row):
        ended[0] += 1
        if keep_rows or (not succeeded(row["status"]) and len(rows) < SHOWN):
            rows.append(row)
        if progress:
            progress(ended[0], total, row)

    out = writer(out_dir, list(points[0]), kept, keep)
    try:
        record.write(out_dir, shared)   # now that the folder's table is this sweep's: a refusal before left it be
        with execution.stop_signals():
            finished, died, stopped = execution.drive(tasks, backend, out, each)
    finally:
        table = out.close()
    _raise_if_cut_short(died, stopped, len(kept) + finished, total, table)
    return sorted(([*kept.held.values()] if keep_rows else []) + rows, key=lambda r: r["run"]), table


def _runs_folder(out_dir):
    out_dir = Path(out_dir)
    try:
        (out_dir / RUNS).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CosimError(f"cannot create {out_dir / RUNS}: {e.strerror}") from None
    return out_dir


def _resumed(resume, out_dir, points, keep, shared, hold):
    """The runs of out_dir that --resume keeps (table.Kept, their rows held if `hold`; none without resume): made
    with the settings `shared` (record.keeps_same refuses others), and done; those whose files hold another keep
    are made again."""
    if resume and (record.keeps_same(out_dir, shared) or not keep.files):
        return done_before(out_dir, points, keep, hold)
    return Kept(None, out_dir, points, keep, hold)


def _backend(sc, fmus, dask, executor, workers, todo):
    """Where the runs go: a Dask cluster, a caller's executor, a local pool, or this process."""
    if dask is not None:
        from . import remote
        return remote.Dask(dask, sc, fmus)
    if executor is not None:
        return execution.Executor(executor)
    workers = workers or os.cpu_count() or 1
    # one worker: the runs in this process; else a pool, of one worker for one run left: a run whose FMU crashes
    # its process fails alone (execution.Pool)
    return execution.InProcess() if workers == 1 else execution.Pool(max(1, min(workers, todo)))


def _raise_if_cut_short(died, stopped, done, total, table):
    """RunFailed when a worker process died, Interrupted when the sweep was stopped: both name the table."""
    if died is not None:
        raise RunFailed(f"a worker process died ({died}); {done} of {total} runs done, table {table} "
                        f"(sweep --resume goes on)", None)
    if stopped:
        raise Interrupted(f"interrupted after {done} of {total} runs; their table is {table} "
                          f"(sweep --resume goes on)", None)


def tally(table):
    """{status: count} of a sweep table, read row by row."""
    with open(table, newline="") as f:
        return Counter(row["status"] for row in csv.DictReader(f))


def label(row, axes):
    return ", ".join(f"{name.split('.')[-1]} = {row[name]:g}" if isinstance(row[name], float)
                     else f"{name.split('.')[-1]} = {row[name]}" for name in axes)


PLOT_SIGNALS = ("plant.F", "controller.F_d")   # what plot draws: F, with F_d, and sigma = F - F_d


def plot(table, path, title=""):
    """F and sigma against time for every successful run of a sweep table (CSV or Parquet) that kept them."""
    from ..analysis import plots
    table = Path(table)
    rows = list(store.rows_of(table))
    if not rows or not {"status", "file"} <= set(rows[0]):
        raise CosimError(f"{table} is not a sweep table of this tool (columns run, ..., status, ..., file)")
    axes = axes_of(rows)
    ok = [r for r in rows if succeeded(r["status"])]
    if not ok:
        raise CosimError(f"{table}: no successful run to draw")
    runs = [(label(r, axes), store.read_results(table.parent / r["file"])) for r in ok if r["file"]]
    if not runs:
        raise CosimError(f"{table}: the sweep kept no run's signals (sweep --keep {','.join(PLOT_SIGNALS)}, "
                         f"or --plot when it runs)")
    missing = [c for c in PLOT_SIGNALS if c not in runs[0][1].columns]
    if missing:
        raise CosimError(f"{table}: the runs kept no {', '.join(missing)} to draw")
    return plots.responses(runs, path, title)


def check_signals(sc, fmus, keep):
    """Fail in one line, before any run, on a kept signal that the system does not record."""
    if keep.signals in (store.ROW, store.ALL):
        return
    from ..master.stepping import recorded
    system = api.system_of(sc, fmus)
    have = [f"{inst}.{x}" for inst, fmu in system.fmus.items() for c in ("input", "output")
            for x in recorded(fmu, c)]
    missing = [name for name in keep.signals if name not in have]
    if missing:
        raise CosimError(f"keep: the system records no {', '.join(missing)} (it records {', '.join(have)})")
