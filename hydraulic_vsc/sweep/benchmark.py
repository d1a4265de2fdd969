"""`hydraulic-vsc bench --dask`: a sweep's runs per second on the local pool against 1 and 2 Dask workers on
this machine (a scheduler and workers started with Dask's command line in a folder of their own, the same
transport as a remote cluster: FMUs, scenario and results all travel), what a run costs the client, and the
client's memory over a long sweep (the scheduler is another process, as on a cluster)."""
import os
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .. import build as builder
from ..endurance import rss

SCENARIO = "robustness"


def _timed(out, build_dir, runs, stop_time, progress=None, **where):
    """(wall [s], the client's CPU [s]) of a sweep of `runs` draws cut to stop_time."""
    from . import run
    wall, cpu = time.perf_counter(), time.process_time()
    run(SCENARIO, vary={"stop_time": [stop_time]}, sample=runs, seed=1, out_dir=out, build_dir=build_dir,
        keep_rows=False, progress=progress, **where)
    return time.perf_counter() - wall, time.process_time() - cpu


def _peak_rss(action):
    """(the action's result, this process's peak resident memory during it, before it) [bytes]."""
    peak, before, done = [rss()], rss(), threading.Event()

    def watch():
        while not done.wait(0.05):
            peak.append(max(peak[-1], rss()))
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        result = action()
    finally:
        done.set()
        watcher.join()
    return result, max(peak), before


def _cluster(folder, workers):
    """(a Client, the processes) of a scheduler and `workers` one-thread workers on loopback, started with
    Dask's command line in `folder` (outside any checkout: see the README)."""
    import distributed
    folder.mkdir(parents=True)
    file = folder / "scheduler.json"
    dask = [sys.executable, "-m"]
    quiet = dict(cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    processes = [subprocess.Popen([*dask, "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(file)], **quiet)]
    deadline = time.monotonic() + 60
    while not file.is_file() and time.monotonic() < deadline:
        time.sleep(0.1)
    processes.append(subprocess.Popen([*dask, "distributed.cli.dask_worker", "--scheduler-file", str(file),
                                       "--nworkers", str(workers), "--nthreads", "1", "--no-dashboard"], **quiet))
    client = distributed.Client(scheduler_file=str(file), timeout=60)
    client.wait_for_workers(workers, timeout=120)
    return client, processes


def lines(build_dir="build", runs=100, long_runs=10_000, stop_time=0.3, paper_runs=60):
    """The report's lines, each as soon as it is measured; every executor is warmed first (workers started,
    FMUs sent and opened). Then `paper_runs` runs of 10 s, the length of the paper's test."""
    import multiprocessing
    from ..bench import cpu
    builder.ensure_built(build_dir)
    yield (f"sweep executors on {cpu()}, {os.cpu_count()} cores (load average {os.getloadavg()[0]:.1f} at the "
           f"start): {runs} runs of `{SCENARIO}` cut to {stop_time:g} s")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))
        clusters = {n: _cluster(out / f"dask{n}", n) for n in (1, 2)}
        where = {"local pool, 2 processes": {"executor": pool},
                 **{f"Dask, {n} worker{'s' * (n > 1)}": {"dask": clusters[n][0]} for n in (1, 2)}}
        try:
            for label, how in where.items():
                _timed(out / "warm", build_dir, 10, stop_time, **how)
            for n, stop in ((runs, stop_time), (paper_runs, 10.0)):
                if stop != stop_time:
                    yield f"{n} runs of `{SCENARIO}` of {stop:g} s:"
                base = None
                for label, how in where.items():
                    wall, cpu_s = _timed(out / f"{label.replace(' ', '_')}-{stop:g}", build_dir, n, stop, **how)
                    base = base or n / wall
                    yield (f"  {label:<26} {n / wall:7.2f} runs/s ({n / wall / base:.2f}x the local pool); "
                           f"client CPU {cpu_s / n * 1e3:.2f} ms a run, so one client feeds about "
                           f"{wall / cpu_s * (2 if '2' in label else 1):.0f} workers of these runs")
            yield f"the client over {long_runs} runs of 3 steps on 2 Dask workers (resident memory, peak so far):"
            marks = []
            start = rss()

            def mark(done, total, row):
                if done % (long_runs // 10) == 0:
                    marks.append((done, rss()))
            (wall, cpu_s), peak, _ = _peak_rss(lambda: _timed(out / "long", build_dir, long_runs, 0.009, mark,
                                                              dask=clusters[2][0]))
            yield "  " + ", ".join(f"{done}: {m / 2**20:.0f} MB" for done, m in marks)
            yield (f"  from {start / 2**20:.0f} MB, peak {peak / 2**20:.0f} MB; {long_runs / wall:.1f} runs/s, "
                   f"client CPU {cpu_s / long_runs * 1e3:.2f} ms a run")
        finally:
            for client, processes in clusters.values():
                client.close()
                for p in reversed(processes):
                    p.terminate()
                    p.wait(30)
            pool.shutdown()
