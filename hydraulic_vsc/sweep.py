"""Parameter sweeps: the grid of runs of one scenario, on all cores, into one table of settings and metrics.

The grid is the product of the scenario's "sweep" axes (or its list of points) and the axes given here,
which replace those of the same name. An axis is an FMU parameter "instance.name", or one of the run
options "step", "stop_time", "coupling". Each run's results go to RUNS/run-NNN.csv; the table (one row a
run: its settings, status, metrics, error) to table.csv. A run that fails is recorded as failed with its
error, and the others go on.

Runs go to worker processes, not threads: each FMU embeds a Python interpreter state of its own modules,
and the GIL would serialise threads anyway.
"""
import csv
import hashlib
import itertools
import math
import multiprocessing
import os
import pickle
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from . import api
from .analysis import metrics
from .files import atomic_open
from .master import COUPLINGS, CosimError, Interrupted, RunFailed, check_time_grid, stop_requested
from .master.cosim import check_loop_settings

RUN_OPTIONS = ("step", "stop_time", "coupling")
TABLE = "table.csv"
RUNS = "runs"


DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high")}


def draws(distributions, n, seed):
    """n points {name: value} drawn from {name: {"type": "normal", "mean", "std"} or {"type": "uniform",
    "low", "high"}} with numpy's generator seeded by `seed`: the same seed, the same draws."""
    import numpy as np
    if not distributions:
        raise CosimError("--sample needs the scenario's 'distributions' ({\"plant.beta\": {\"type\": \"normal\", "
                         "\"mean\": 689e6, \"std\": 3e7}, ...})")
    rng = np.random.default_rng(seed)
    columns = {}
    for name, spec in distributions.items():
        if "." not in name:
            raise CosimError(f"distribution '{name}': name a parameter as INSTANCE.NAME, e.g. plant.beta")
        kind = spec.get("type") if isinstance(spec, dict) else None
        if kind not in DISTRIBUTIONS or set(spec) != {"type", *DISTRIBUTIONS[kind]}:
            raise CosimError(f"distribution of {name}: give type normal (mean, std) or uniform (low, high), "
                             f"got {spec!r}")
        a, b = (spec[k] for k in DISTRIBUTIONS[kind])
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (a, b)) \
                or (kind == "normal" and b < 0) or (kind == "uniform" and b < a):
            raise CosimError(f"distribution of {name}: {DISTRIBUTIONS[kind]} must be finite numbers, "
                             f"{'std >= 0' if kind == 'normal' else 'low <= high'} (got {a!r}, {b!r})")
        columns[name] = rng.normal(a, b, n) if kind == "normal" else rng.uniform(a, b, n)
    return [{name: float(values[i]) for name, values in columns.items()} for i in range(n)]


def grid(scenario, vary=None, sample=0, seed=0):
    """The list of points {axis: value}: the scenario's sweep (a grid {axis: [values]}, or a list of points)
    combined with the grid `vary`, whose axes replace those of the same name, and, with sample > 0, with
    that many draws from the scenario's distributions at each point."""
    vary = vary or {}
    base = scenario.sweep if isinstance(scenario.sweep, list) else \
        _product({k: v for k, v in scenario.sweep.items() if k not in vary})
    extra = _product(vary)
    points = [{**{k: v for k, v in p.items() if k not in vary}, **q} for p in base for q in extra]
    if sample:
        drawn = draws(scenario.distributions, sample, seed)
        points = [{**p, **d} for p in points for d in drawn]
    for name in {k for p in points for k in p}:
        if name not in RUN_OPTIONS and "." not in name:
            raise CosimError(f"sweep axis '{name}' must be INSTANCE.NAME or one of {', '.join(RUN_OPTIONS)}")
    if len({frozenset(p) for p in points}) > 1:
        raise CosimError("the points of a sweep must all set the same names")
    return points


def _product(axes):
    for name, values in axes.items():
        if not values:
            raise CosimError(f"sweep axis {name} has no values")
    return [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())]


def split_point(point):
    """(parameter values, run options) of a grid point, run options converted and checked."""
    options = {}
    for name in RUN_OPTIONS:
        if name not in point:
            continue
        value = point[name]
        if name == "coupling":
            if value not in COUPLINGS:
                raise CosimError(f"coupling must be one of {', '.join(COUPLINGS)} (got {value!r})")
        else:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise CosimError(f"{name} must be a number (got {value!r})") from None
        options[name] = value
    return {k: v for k, v in point.items() if k not in RUN_OPTIONS}, options


_SYSTEM = {}   # this worker's system, by what defines it: its FMUs opened once, for all the sweep's runs


def _system(scenario, fmus, isolation):
    """The CoSimulation of the sweep's system in this worker: made at its first run, then reused, so a run
    neither rereads the model descriptions nor checks the connections again (the FMUs stay unzipped too,
    see master.fmu). A changed FMU file (its content's digest, not its time stamp: a copy keeps the time) or
    another system makes a new one."""
    key = pickle.dumps((sorted((k, str(v), _digest(v)) for k, v in fmus.items()), scenario.connections,
                        scenario.signals, str(scenario.folder), scenario.names, scenario.events,
                        scenario.feedthrough, scenario.inputs, isolation))
    if key not in _SYSTEM:
        _SYSTEM.clear()
        _SYSTEM[key] = api.system_of(scenario, fmus, **isolation)
    system = _SYSTEM[key]
    for fmu in system.fmus.values():
        fmu.log.clear()   # each run's results carry its own log
    return system


_DIGESTS = {}   # (path, size, time stamp) -> the digest of the FMU file's bytes


def _digest(path):
    """A digest of the file's bytes, read again only when its size or time stamp changes."""
    stat = os.stat(path)
    mark = (str(path), stat.st_size, stat.st_mtime_ns)
    if mark not in _DIGESTS:
        _DIGESTS[mark] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _DIGESTS[mark]


def _run_point(task):
    """Run one grid point, write its CSV, return its table row. Runs in a worker process."""
    index, scenario, parameters, point, fmus, out, window, isolation = task
    settings, options = split_point(point)
    row = {"run": index, **point, "status": "ok", "error": "", "file": f"{RUNS}/{out.name}"}
    results = None
    try:
        system = _system(scenario, fmus, isolation)
        system.parameters = system.checked({**parameters, **settings})
        results = api.run_system(system, scenario, options.get("step"), options.get("stop_time"),
                                 options.get("coupling"))
    except Interrupted:   # Ctrl-C stops the sweep, not just this run
        _SYSTEM.clear()
        raise
    except RunFailed as e:
        results, row["status"], row["error"] = e.results, "failed", str(e)
    except CosimError as e:
        row["status"], row["error"] = "failed", str(e)
    except BaseException:   # a surprise (a bug, an OSError): no system is kept after it
        _SYSTEM.clear()
        raise
    if row["status"] != "ok":
        _SYSTEM.clear()   # a failed FMU starts the next run afresh
    if results is not None and len(results.time):
        api.write_csv(results, out)
    else:
        row["file"] = ""
    if row["status"] == "ok" and metrics.applies(results):   # a system of other FMUs has no metrics
        try:
            row.update(metrics.of_results(results, window))
        except CosimError as e:
            row["status"], row["error"] = "no metrics", str(e)
    return row


def run(scenario, vary=None, set=None, swap=None, out_dir="sweep", workers=None, build_dir="build",
        window=1.0, progress=None, names=None, scale=None, sample=0, seed=0, executor=None, resume=False,
        isolate=False, timeout=None, feedthrough=None, tolerance=None):
    """Run the grid; return (rows, path of the table). progress(done, total, row) is called after each run.

    workers: processes (default: all cores, at most one per run); 1 runs in this process.
    executor: a concurrent.futures-style executor to run on instead (e.g. a Dask client's
    get_executor()); its workers need this project installed and the FMUs and out_dir at the same paths.
    resume: keep the runs that out_dir's table already records as done (same settings, status ok).
    isolate, timeout: as for api.run, in every run: an FMU that crashes or hangs fails its run, not the sweep.
    feedthrough, tolerance: as for api.run.
    """
    sc = api.load_scenario(scenario)
    points = grid(sc, vary, sample, seed)
    fmus = api.resolve_fmus(sc, swap, build_dir)
    sc = api.adjusted(sc, names, scale, feedthrough, tolerance)
    parameters = {**sc.parameters, **(set or {})}
    check_points(sc, fmus, parameters, points)
    out_dir = Path(out_dir)
    try:
        (out_dir / RUNS).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CosimError(f"cannot create {out_dir / RUNS}: {e.strerror}") from None
    kept = _done_before(out_dir, points) if resume else {}
    isolation = dict(isolate=isolate, timeout=timeout)
    tasks = [(i, sc, parameters, point, fmus, out_dir / RUNS / f"run-{i:03d}.csv", window, isolation)
             for i, point in enumerate(points) if i not in kept]
    workers = max(1, min(workers or os.cpu_count() or 1, len(tasks) or 1))
    rows = list(kept.values())
    total = len(points)

    def done(row):
        rows.append(row)
        if progress:
            progress(len(rows), total, row)

    broken = execute(tasks, workers, executor, done)
    rows.sort(key=lambda r: r["run"])
    table = write_table(rows, list(points[0]), out_dir / TABLE)
    if broken is not None:
        raise RunFailed(f"a worker process died ({broken}); {len(rows)} of {len(tasks)} runs done, table {table}",
                        None)
    if len(rows) < total:
        raise Interrupted(f"interrupted after {len(rows)} of {total} runs; their table is {table} "
                          f"(sweep --resume goes on)", None)
    return rows, table


def check_points(sc, fmus, parameters, points):
    """Fail in one line, before any run starts, on a bad name or value at any point of the grid. The system is
    built and checked once; the points differ only in their parameters and time grid."""
    check_loop_settings(sc.tolerance, sc.loop_tolerance, sc.loop_passes)
    system = None
    for point in points:
        settings, options = split_point(point)
        check_time_grid(options.get("step", sc.step), sc.start_time, options.get("stop_time", sc.stop_time))
        system = system or api.system_of(sc, fmus)
        system.checked({**parameters, **settings})


def execute(tasks, workers, executor, done):
    """Run the tasks (on `executor`, in this process for one worker, else in spawned worker processes), calling
    done(row) as each ends; a stop request (Ctrl-C, SIGTERM) cancels the runs not started. Returns the
    BrokenProcessPool error if a worker died (an FMU crashed its process), else None."""
    def collect(pool):
        futures = [pool.submit(_run_point, task) for task in tasks]
        for future in as_completed(futures):
            done(future.result())
            if stop_requested():
                for f in futures:
                    f.cancel()
                break

    try:
        if executor is not None:
            collect(executor)
        elif workers == 1:
            for task in tasks:
                done(_run_point(task))
        else:
            # spawn, not fork: a forked child would inherit the parent's loaded FMUs and fmpy's logger state
            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                collect(pool)
    except Interrupted:
        pass
    except BrokenProcessPool as e:
        return e
    return None


def _done_before(out_dir, points):
    """{index: row} of the points that an earlier table in out_dir records as run with status ok, with the
    same settings at the same index and its result file present."""
    path = out_dir / TABLE
    if not path.is_file():
        return {}
    kept = {}
    for row in read_table(path):
        i = row.get("run")
        if not isinstance(i, float) or not i.is_integer() or not 0 <= i < len(points):
            continue
        i, point = int(i), points[int(i)]
        same = all(str(row.get(k)) == str(v) or row.get(k) == v for k, v in point.items())
        if same and row.get("status") == "ok" and row.get("file") and (out_dir / row["file"]).is_file():
            kept[i] = {**row, "run": i, **point}
    return kept


def write_table(rows, axes, path):
    """The sweep table as CSV, atomically: run, the axes, status, the metrics, error, file."""
    fields = ["run", *axes, "status", *metrics.NAMES, "error", "file"]
    with atomic_open(path, newline="") as f:
        writer = csv.DictWriter(f, fields, restval="")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    return path


def read_table(path):
    """The rows of a sweep table, numbers as floats and empty cells as None."""
    def value(text):
        if text == "":
            return None
        try:
            return float(text)
        except ValueError:
            return text
    try:
        with open(path, newline="") as f:
            return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(f)]
    except OSError as e:
        raise CosimError(f"cannot read sweep table {path}: {e.strerror}") from None


def axes_of(rows):
    """The axis names of a sweep table's rows: the columns between "run" and "status"."""
    names = list(rows[0]) if rows else []
    return names[names.index("run") + 1:names.index("status")] if "status" in names else []


def label(row, axes):
    return ", ".join(f"{name.split('.')[-1]} = {row[name]:g}" if isinstance(row[name], float)
                     else f"{name.split('.')[-1]} = {row[name]}" for name in axes)


def plot(table, path, title=""):
    """F and sigma against time for every successful run of a sweep table."""
    from .analysis import plots
    table = Path(table)
    rows = read_table(table)
    if not rows or not {"status", "file"} <= set(rows[0]):
        raise CosimError(f"{table} is not a sweep table of this tool (columns run, ..., status, ..., file)")
    axes = axes_of(rows)
    runs = [(label(r, axes), api.read_csv(table.parent / r["file"])) for r in rows if r["status"] == "ok"]
    if not runs:
        raise CosimError(f"{table}: no successful run to draw")
    return plots.responses(runs, path, title)
