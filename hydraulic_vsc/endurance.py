"""Many runs in one process, as a Monte Carlo study makes them: does the thousandth run cost what the first
did, and does the process grow? And what does a `run` process import? Figures for `hydraulic-vsc bench`.

Each measurement runs in a fresh Python process of its own, so that what the bench did before does not
count, and prints one JSON line.
"""
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# the modules a plain `run` must not load: plots, the report, the sweeps, SSP, and what they pull in
# a name here covers the modules whose names begin with it (report: report_figures, report_faults, reporting)
NOT_FOR_RUN = ("matplotlib", "scipy", "hydraulic_vsc.analysis.report", "hydraulic_vsc.analysis.beyond",
               "hydraulic_vsc.analysis.plots", "hydraulic_vsc.sweep", "hydraulic_vsc.ssp",
               "hydraulic_vsc.master.isolated", "multiprocessing")


def rss():
    """This process's resident memory [bytes] (Linux: /proc; elsewhere the peak, from getrusage)."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _stats(times, before, after):
    """{first_s, last_s: the median CPU time [s] a run of the first and the last thousand runs (a tenth
    when fewer), growth_mb, sys_path and sys_modules: (before, after)}. CPU time of this process and the
    median, because the other processes of a shared machine take the cores in bursts."""
    k = max(1, min(1000, len(times) // 10))
    return {"runs": len(times), "block": k, "first_s": statistics.median(times[:k]),
            "last_s": statistics.median(times[-k:]), "growth_mb": (after["rss"] - before["rss"]) / 1e6,
            "sys_path": (before["path"], after["path"]), "sys_modules": (before["modules"], after["modules"])}


def _state():
    return {"rss": rss(), "path": len(sys.path), "modules": len(sys.modules)}


def consecutive_runs(count, build_dir, stop_time=0.03, warm=20):
    """In this process: `count` consecutive api.run calls of the baseline cut to stop_time, after `warm`."""
    from . import api
    sc = api.load_scenario()
    for _ in range(warm):
        api.run(sc, stop_time=stop_time, build_dir=build_dir)
    before, times = _state(), []
    for _ in range(count):
        t = time.process_time()
        api.run(sc, stop_time=stop_time, build_dir=build_dir)
        times.append(time.process_time() - t)
    return _stats(times, before, _state())


def sweep_in_one_worker(count, build_dir, out_dir, stop_time=0.3):
    """In this process, as a sweep's one worker: `robustness --sample count` cut to stop_time."""
    from . import sweep
    sweep.run("robustness", vary={"stop_time": [stop_time]}, sample=20, workers=1, out_dir=out_dir,
              build_dir=build_dir)   # the first runs import and allocate what later runs reuse
    stamps = []
    before = _state()
    sweep.run("robustness", vary={"stop_time": [stop_time]}, sample=count, workers=1, out_dir=out_dir,
              build_dir=build_dir, progress=lambda done, total, row: stamps.append(time.process_time()))
    return _stats([b - a for a, b in zip(stamps, stamps[1:])], before, _state())


def in_fresh_process(function, *args, module="endurance"):
    """Run a measurement of this module (or of another hydraulic_vsc module: its name, its arguments: JSON
    values) in a fresh interpreter."""
    code = (f"import json, sys; from hydraulic_vsc import {module}; "
            f"print(json.dumps({module}.{function}(*json.loads(sys.argv[1]))))")
    out = subprocess.run([sys.executable, "-c", code, json.dumps([str(a) if not isinstance(a, (int, float))
                                                                   else a for a in args])],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_imports(build_dir, out):
    """(import time [s] of `run`'s modules by -X importtime, {module: s} of the largest, [modules of
    NOT_FOR_RUN it loaded]) for a `hydraulic-vsc run` process."""
    cmd = [sys.executable, "-X", "importtime", "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(build_dir),
           "--stop-time", "0.03", "--out", str(out)]
    err = subprocess.run(cmd, capture_output=True, text=True, check=True).stderr
    total, top, loaded = 0.0, {}, []
    for line in err.splitlines():
        if not line.startswith("import time:") or "|" not in line or "cumulative" in line:
            continue
        _, cumulative, name = line.split("|")
        seconds, name = int(cumulative) * 1e-6, name.rstrip()
        if not name.startswith("  "):   # a top-level import: its cumulative time counts once
            total += seconds
        name = name.strip()
        if name in ("numpy", "fmpy", "hydraulic_vsc.cli"):
            top[name] = max(top.get(name, 0.0), seconds)
        if any(name.startswith(unwanted) for unwanted in NOT_FOR_RUN):
            loaded.append(name)
    return total, top, loaded
