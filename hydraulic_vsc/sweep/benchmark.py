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


def _timed(out, build_dir, runs, stop_time, **where):
    """(wall [s], the client's CPU [s]) of a sweep of `runs` draws cut to stop_time."""
    from . import run
    wall, cpu = time.perf_counter(), time.process_time()
    run(SCENARIO, vary={"stop_time": [stop_time]}, sample=runs, seed=1, out_dir=out, build_dir=build_dir,
        keep_rows=False, **where)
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


def measure(build_dir="build", runs=200, stop_time=0.3, memory_runs=10_000):
    """The figures, each executor warmed first (workers started, FMUs sent and opened), measured in turns."""
    import multiprocessing
    builder.ensure_built(build_dir)
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))
        clusters = {n: _cluster(out / f"dask{n}", n) for n in (1, 2)}
        where = {"local pool, 2 processes": {"executor": pool},
                 **{f"Dask, {n} worker{'s' * (n > 1)}": {"dask": clusters[n][0]} for n in (1, 2)}}
        try:
            for label, how in where.items():
                _timed(out / "warm", build_dir, 10, stop_time, **how)
            for label, how in where.items():
                figures[label] = _timed(out / label.replace(" ", "_"), build_dir, runs, stop_time, **how)
            short, peak_short, _ = _peak_rss(lambda: _timed(out / "short", build_dir, memory_runs // 10, 0.009,
                                                            dask=clusters[2][0]))
            (wall, cpu), peak, before = _peak_rss(lambda: _timed(out / "long", build_dir, memory_runs, 0.009,
                                                                 dask=clusters[2][0]))
        finally:
            for client, processes in clusters.values():
                client.close()
                for p in reversed(processes):
                    p.terminate()
                    p.wait(30)
            pool.shutdown()
    return figures, (memory_runs, wall, cpu, peak, before, peak_short)


def lines(build_dir="build", runs=200):
    from ..bench import cpu
    figures, (n, wall, client_cpu, peak, before, peak_short) = measure(build_dir, runs)
    out = [f"sweep executors on {cpu()}, {os.cpu_count()} cores: {runs} runs of `{SCENARIO}` cut to 0.3 s, "
           f"each executor warmed first"]
    base = runs / figures["local pool, 2 processes"][0]
    for label, (w, c) in figures.items():
        out.append(f"  {label:<26} {runs / w:7.1f} runs/s ({runs / w / base:.2f}x the local pool); "
                   f"client CPU {c / runs * 1e3:.2f} ms a run")
    per_run = client_cpu / n
    wall_1, cpu_1 = figures["Dask, 1 worker"]
    out += [f"client over {n} runs of 3 steps on 2 Dask workers: {n / wall:.0f} runs/s, client CPU "
            f"{per_run * 1e3:.2f} ms a run; peak RSS {peak / 2**20:.0f} MB ({(peak - before) / 2**20:+.0f} MB "
            f"over the sweep; {peak_short / 2**20:.0f} MB peak over {n // 10} runs)",
            f"  one client feeds about {wall_1 / cpu_1:.0f} workers of this CPU on runs of 0.3 s, "
            f"{2 * wall / client_cpu:.0f} on runs of 3 steps (a run's wall on a worker over the client's CPU a run)"]
    return out
