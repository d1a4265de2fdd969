"""What a large study costs, for `hydraulic-vsc bench`: bytes per run, a sweep run's fixed cost and memory,
an exchange step against the floor of its FMI calls, the plant's kernel and the law, and runs per second of
the paper's 10 s test, each side by side with the path a sweep took before (every run's signals as CSV, fresh
instances every run, the exchanges in Python). Prints nothing itself, asserts nothing.
"""
import contextlib
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from array import array
from pathlib import Path

from . import build as builder, endurance, store

STUDY = "robustness-rig"   # the Monte Carlo study on the rig: 10 s runs of the paper's test, two structures
# the path before: every signal as CSV, fresh instances, the exchanges in Python
TODAY = dict(reuse="none", keep=("all", "csv"), native="0")
NOW = dict(reuse="project", keep=("row",), native="1")   # the default now: the row only, instances reset, C
WARM = 6   # runs a sweep makes before its rate is taken: the workers' start and first runs
MEMORY_RUNS = 10_000   # the runs over which a worker's memory must stay flat


def _sweep(out_dir, build_dir, sample, path, workers, stop_time=None, progress=None):
    """(the times [s, perf_counter] at which the runs of STUDY --sample `sample` ended on a path, table); the
    rows are left in the table, as the CLI does. The path's exchanges (C or Python) hold in the workers too."""
    from . import sweep
    vary = {"stop_time": [stop_time]} if stop_time is not None else None
    ended = []
    with _exchanges(path):
        _, table = sweep.run(STUDY, vary=vary, sample=sample, workers=workers, out_dir=out_dir, build_dir=build_dir,
                             reuse=path["reuse"], keep=store.Keep(*path["keep"]), keep_rows=False,
                             progress=lambda done, total, row: (ended.append(time.perf_counter()),
                                                                progress and progress(done, total, row)))
    return ended, table


@contextlib.contextmanager
def _exchanges(path):
    """The path's exchanges, C or Python (HVSC_NATIVE, master.native), while in the block: read at every run,
    by this process and by the workers it starts."""
    before = os.environ.get("HVSC_NATIVE")
    os.environ["HVSC_NATIVE"] = path["native"]
    try:
        yield
    finally:
        if before is None:
            del os.environ["HVSC_NATIVE"]
        else:
            os.environ["HVSC_NATIVE"] = before


def disk_bytes(folder):
    return sum(p.stat().st_size for p in Path(folder).rglob("*") if p.is_file())


def throughput(build_dir, out, sample=30, workers=None, repeat=2):
    """{path: (runs per second, bytes per run, start [s])} of `STUDY --sample sample` (2 sample points per
    draw) on `workers` processes (default: all cores), today's path and the new one in turns, the best of
    `repeat`: the rate is the steady one, from the end of run WARM to the end of the last; start is the time
    to the end of run WARM less what those runs take at that rate (the workers' start, the FMUs' loading)."""
    workers = workers or os.cpu_count() or 1
    best = {"today": (0.0, 0.0, 0.0), "now": (0.0, 0.0, 0.0)}
    for k in range(repeat):
        for name, path in (("today", TODAY), ("now", NOW)):
            folder = Path(out) / f"{name}{k}"
            t = time.perf_counter()
            ended, _ = _sweep(folder, build_dir, sample, path, workers)
            rate = (len(ended) - WARM) / (ended[-1] - ended[WARM - 1])
            if rate > best[name][0]:
                best[name] = (rate, disk_bytes(folder) / len(ended), ended[WARM - 1] - t - WARM / rate)
    return best


def formats(build_dir, out, runs=6):
    """{format: bytes per run} of whole runs of the study's first point: CSV, Parquet float64 and float32."""
    from . import api
    sizes = {"csv": 0, "float64": 0, "float32": 0}
    sc = api.load_scenario(STUDY)
    for i in range(runs):
        res = api.run(sc, set={**sc.sweep[i % 2], "plant.k_e": 30e3 + 25e3 * i}, build_dir=build_dir)
        sizes["csv"] += api.write_csv(res, Path(out) / f"{i}.csv").stat().st_size
        for precision in ("float64", "float32"):
            path = store.write_run(res, Path(out) / f"{i}-{precision}.parquet", precision)
            sizes[precision] += path.stat().st_size
    return {k: v / runs for k, v in sizes.items()}


def one_worker(count, build_dir, out_dir, which, stop_time=0.003, warm=1000):
    """In this process, as a sweep's worker and its writer: `count` runs of one exchange step (a run's fixed
    cost) of the study, each written as the path keeps it, on today's path or the new one, after `warm` runs
    (imports, the allocator's pools filling): the CPU time a run (first and last thousand) and the growth of
    the process. The sweep's grid (its draws as columns, Points, in its main process) is made before."""
    from . import api
    from .reuse import project_instances
    from .sweep import grid
    from .sweep.table import ResultWriter
    from .sweep.task import run_point
    path = TODAY if which == "today" else NOW
    sc = api.load_scenario(STUDY)
    fmus = api.resolve_fmus(sc, None, build_dir)
    points = grid(sc, {"stop_time": [stop_time]}, (warm + count) // 2 + 1, 0)
    keep = store.Keep(*path["keep"])
    instances = frozenset(project_instances(fmus)) if path["reuse"] == "project" else frozenset()
    Path(out_dir, "runs").mkdir(parents=True, exist_ok=True)
    writer = ResultWriter(out_dir, list(points[0]), keep=keep)
    # the times in an array made before: a list of floats would grow the process by 32 bytes a run itself
    times, before = array("d", bytes(8 * (warm + count))), None
    with _exchanges(path):
        for i in range(warm + count):
            if i == warm:
                before = endurance._state()
            t = time.process_time()
            writer.add(*run_point((i, sc, dict(sc.parameters), points[i], fmus, 1.0,
                                   dict(isolate=False, timeout=None), instances, keep)))
            times[i] = time.process_time() - t
    after = endurance._state()
    writer.close()
    return endurance._stats(times[warm:], before, after)


def pool_cost(build_dir, out, small=100, large=1100, workers=None):
    """CPU time [s] of a one-step run in a local sweep of STUDY on `workers` processes (default: all cores),
    counting every process (the sweep's own, its pool's workers): the difference of a sweep of `large` and one
    of `small` draws (2 points each), so that the workers' start and the FMUs' loading, in both, cancel."""
    import resource

    def cpu():
        own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime
    spent = {}
    for n in (small, large):
        start = cpu()
        _sweep(Path(out) / f"pool{n}", build_dir, n, NOW, workers or os.cpu_count() or 1, stop_time=0.003)
        spent[n] = cpu() - start
    return (spent[large] - spent[small]) / (2 * (large - small))


def _fastest(takes):
    """Of one_worker's figures in several processes: the fastest one's CPU times, the largest growth."""
    fastest = min(takes, key=lambda t: t["last_s"])
    return {**fastest, "growth_mb": max(t["growth_mb"] for t in takes)}


def kernel_us(build_dir, commands, h=0.003, repeat=5):
    """us per 3 ms step of the plant kernel the plant FMU carries (compiled, if it was), in a fresh process
    that imports it from the FMU's own resources, on the commands of a run: the best of `repeat`."""
    with tempfile.TemporaryDirectory() as tmp:
        fmu = builder.fmu_path("HydraulicActuator", build_dir)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp)
        code = ("import importlib, sys, time, json; sys.path.insert(0, sys.argv[1]); "   # the FMU's own package
                "plant = importlib.import_module(sys.argv[2] + '.plant'); "
                "HydraulicActuator, PlantParameters, kernel = plant.HydraulicActuator, plant.PlantParameters, "
                "plant.kernel; "
                "us = json.loads(sys.stdin.read()); best = 1e9\n"
                f"for _ in range({repeat}):\n"
                "    m = HydraulicActuator(PlantParameters()); t = time.perf_counter()\n"
                "    for u in us:\n"
                f"        m.set_command(u); m.advance({h})\n"
                "    best = min(best, (time.perf_counter() - t) / len(us))\n"
                "print(best * 1e6, kernel())")
        import json
        out = subprocess.run([sys.executable, "-c", code, str(Path(tmp) / "resources"), builder.package_of(fmu)],
                             input=json.dumps([float(u) for u in commands]), capture_output=True, text=True,
                             check=True).stdout.split(maxsplit=1)
    return float(out[0]), out[1].strip()


def grid_cost(build_dir, sample=500_000):
    """(runs, seconds to make and check the grid of STUDY --sample `sample` as a sweep does before its first run,
    MB the grid holds by tracemalloc, taken apart: it slows what it traces)."""
    import tracemalloc
    from . import api
    from .sweep import check_points, grid
    sc = api.load_scenario(STUDY)
    fmus = api.resolve_fmus(sc, None, build_dir)
    start = time.perf_counter()
    check_points(sc, fmus, dict(sc.parameters), grid(sc, None, sample, 0))
    seconds = time.perf_counter() - start
    tracemalloc.start()
    try:
        points = grid(sc, None, sample, 0)
        return len(points), seconds, tracemalloc.get_traced_memory()[0] / 1e6
    finally:
        tracemalloc.stop()


def measure(build_dir, m, runs):
    """The study figures into the bench's namespace m (which has per_step, calls and law_us already)."""
    with tempfile.TemporaryDirectory() as tmp:
        m.kernel_us, m.kernel_kind = kernel_us(build_dir, m.commands)
        m.formats = formats(build_dir, tmp)
        m.rates = throughput(build_dir, tmp)
        # each path twice, in turns, in fresh processes: a slow spell of a shared machine slows one take, not both
        counts = {"today": runs, "now": max(runs, MEMORY_RUNS)}
        takes = [{which: endurance.in_fresh_process("one_worker", counts[which], str(build_dir),
                                                    str(Path(tmp) / which), which, module="studies")
                  for which in ("today", "now")} for _ in range(2)]
        m.fixed = {which: _fastest([t[which] for t in takes]) for which in ("today", "now")}
        m.pool_s = pool_cost(build_dir, tmp)
    m.grid = grid_cost(build_dir)
    calls = m.calls
    m.fmi_us = 2 * calls["setReal"] + 3 * calls["getReal"] + 2 * calls["doStep"]
    m.floor_us = m.fmi_us + m.kernel_us + m.law_us
    return m


def lines(m, cpu):
    today, now = m.rates["today"], m.rates["now"]
    f, fixed = m.formats, m.fixed
    growth = fixed["now"]["growth_mb"]

    def verdict(ok):
        return "met" if ok else "NOT MET"
    study_min = (now[2] + 1e4 / now[0]) / 60   # the start, then 10^4 runs at the steady rate
    return ["", f"large studies ({STUDY}: 10 s runs of the paper's test; {cpu}; today = the path before: "
            "every run's signals as CSV, fresh instances, the exchanges in Python; now = the default: the table row "
            "only, instances reset, the exchanges in C):",
            f"  runs per second on {os.cpu_count()} cores, once the workers run: today {today[0]:.1f}, now "
            f"{now[0]:.1f} (target >= 12: {verdict(now[0] >= 12)}); the workers' start {now[2]:.1f} s",
            f"  a 10^4-run study at that rate, with the start: {study_min:.1f} min (target < 15 min: "
            f"{verdict(study_min < 15)})",
            f"  bytes per run: today {today[1] / 1e3:.1f} kB, now {now[1] / 1e3:.2f} kB, {now[1] / today[1]:.4f} "
            f"of today (target <= 0.1: {verdict(now[1] <= 0.1 * today[1])})",
            f"  every signal kept: CSV {f['csv'] / 1e3:.0f} kB, Parquet float64 {f['float64'] / 1e3:.0f} kB "
            f"({f['float64'] / f['csv']:.2f} of CSV, target <= 0.5: {verdict(f['float64'] <= 0.5 * f['csv'])}), "
            f"float32 {f['float32'] / 1e3:.0f} kB ({f['float32'] / f['csv']:.2f})",
            f"  a sweep run's fixed cost (runs of one exchange step in one worker, CPU median of the last "
            f"{fixed['now']['block']}, the faster of two processes): today {fixed['today']['last_s'] * 1e3:.2f} "
            f"ms, now {fixed['now']['last_s'] * 1e3:.2f} ms (target <= 2 ms: "
            f"{verdict(fixed['now']['last_s'] <= 2e-3)})",
            f"  the same in a local sweep on {os.cpu_count()} workers, every process's CPU: now "
            f"{m.pool_s * 1e3:.2f} ms (the pool's passing of tasks and rows is the difference)",
            f"  the grid of a {m.grid[0]:,}-run study, made and checked before its first run: {m.grid[1]:.2f} s, "
            f"{m.grid[2]:.1f} MB held",
            f"  memory over such runs (the larger of two processes): today {fixed['today']['growth_mb']:+.2f} MB "
            f"over {fixed['today']['runs']}, now {growth:+.2f} MB over {fixed['now']['runs']} (target < 1 MB "
            f"over 10^4: {verdict(growth < 1.0 and fixed['now']['runs'] >= MEMORY_RUNS)})",
            f"  an exchange step {m.per_step:.1f} us against its floor {m.floor_us:.1f} us (its seven FMI calls, one "
            f"value each on the trivial FMU, {m.exchanges}, {m.fmi_us:.1f}; plant kernel ({m.kernel_kind}) "
            f"{m.kernel_us:.1f}; law {m.law_us:.1f}): {m.per_step / m.floor_us:.2f}x (target <= 1.25: "
            f"{verdict(m.per_step <= 1.25 * m.floor_us)})"]
