"""hydraulic-vsc bench: what one run costs, where the time of an exchange step goes, and how the plant's
integrator and FMU compare with a plant FMU compiled from C. Prints its figures; asserts nothing."""
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from .controller import ControllerParameters, ForceController, control
from .plant import HydraulicActuator, PlantParameters, force, rhs_of

from . import api, build as builder, endurance, studies, yardstick
from .analysis import accuracy
from .master import FMU, CoSimulation, native

SPAN = 10.0   # the paper's step test


def cpu():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def best(f, repeat=3):
    """(the least wall time [s] of `repeat` calls of f(), the last call's result)."""
    seconds, result = math.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        result = f()
        seconds = min(seconds, time.perf_counter() - t)
    return seconds, result


def whole_process(build_dir, out):
    """Wall time [s] of `hydraulic-vsc run` as a fresh process: start, imports, FMU load, run, CSV."""
    cmd = [sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(build_dir), "--out", str(out)]
    return best(lambda: subprocess.run(cmd, check=True, capture_output=True))[0]


def loop_per_step(build_dir, isolate=False):
    """(loop [s] for the baseline, number of exchange steps, one run's Results): the stepping loop alone, the
    best of seven runs (0.1 s each; another process's work only ever adds), of three with isolate: each FMU in
    its worker process (--isolate)."""
    runs = [api.run(build_dir=build_dir, isolate=isolate) for _ in range(3 if isolate else 7)]
    return min(r.loop_s for r in runs), len(runs[0].time) - 1, runs[0]


def fmi_call_costs(build_dir, n=5000):
    """({call: us} of setReal, getReal and doStep of one value of the trivial SignalSource, made as the stepping
    loop makes them (from C, master.native, where it runs there); the same through the master's Python
    accessors; where the first were made)."""
    fmu = FMU(builder.fmu_path("SignalSource", build_dir), "probe")
    fmu.instantiate(0.0, 1e9)
    try:
        fmu.enter_initialization()
        fmu.call("exitInitializationMode")
        read, step = fmu.reader(["y"]), fmu.stepper()
        write = fmu.writer(["value"])   # a parameter: the cost of a set, not its effect
        costs = {}
        for name, f in (("getReal", read), ("setReal", lambda: write([0.0])),
                        ("doStep", lambda: step(0.0, 0.003))):
            t = time.perf_counter()
            for _ in range(n):
                f()
            costs[name] = (time.perf_counter() - t) / n * 1e6
        if native.status() != "compiled":
            return costs, costs, f"from Python ({native.status()})"
        return native.call_costs(fmu, "y", "value", 4 * n), costs, "from C, as the loop makes them"
    finally:
        fmu.free()


def step_parts(build_dir):
    """An exchange step's figures, taken together: the loop (loop_per_step), the FMI calls (fmi_call_costs)
    and the modules (module_costs, the best of three, as the loop's)."""
    loop, n, res = loop_per_step(build_dir)
    calls, python_calls, exchanges = fmi_call_costs(build_dir)
    costs = [module_costs(res) for _ in range(3)]
    plant_us, law_us, eq22_us = (min(c[i] for c in costs) for i in range(3))
    return dict(loop=loop, n=n, res=res, calls=calls, python_calls=python_calls, exchanges=exchanges,
                plant_us=plant_us, law_us=law_us, eq22_us=eq22_us)


def module_costs(res, h=0.003):
    """us per 3 ms step of the plant module (the run `res`'s own commands), of the law's step as the controller
    FMU takes it (the sampled controller's command, observed values and advance, on the run's own samples),
    and per call of eq (22) alone."""
    commands = res["plant.u"][:-1]
    m = HydraulicActuator(PlantParameters())
    t = time.perf_counter()
    for u in commands:
        m.set_command(u)
        m.advance(h)
    plant_us = (time.perf_counter() - t) / len(commands) * 1e6
    p = ControllerParameters()
    law = ForceController(p)
    samples = list(zip(*(res[f"controller.{x}"][:-1].tolist() for x in ("F", "F_d", "v", "p_i", "p_o", "x"))))
    t = time.perf_counter()
    for F, F_d, v, p_i, p_o, x in samples:
        law.command(F, F_d, v, p_i, p_o)
        law.observed(F, F_d, x)
        law.advance(h, F, F_d, v, p_i, p_o, x)
    law_us = (time.perf_counter() - t) / len(samples) * 1e6
    n = 20000
    t = time.perf_counter()
    for _ in range(n):
        control(p, 500.0, 1000.0, 0.01, 1.0e7, 8.0e6)
    return plant_us, law_us, (time.perf_counter() - t) / n * 1e6


def rk4_model(substeps):
    """A fixed-step classical Runge-Kutta replay of the plant, the other integrator design compared."""
    p = PlantParameters()

    def run(us, h, valve_dynamics):
        y = (0.0, 0.0, p.p_s / 2, p.p_s / 2, 0.0)
        rows, dt = [], h / substeps
        for u in [*us, None]:
            rows.append([force(p, y[2], y[3]), *y])
            if u is None:
                break
            if not valve_dynamics:
                y = y[:4] + (p.k_sp * u,)
            f = rhs_of(p, u, valve_dynamics)
            for _ in range(substeps):
                k1 = f(y)
                k2 = f([a + dt / 2 * b for a, b in zip(y, k1)])
                k3 = f([a + dt / 2 * b for a, b in zip(y, k2)])
                k4 = f([a + dt * b for a, b in zip(y, k3)])
                y = tuple(a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4))
        return np.array(rows)
    return run


def integrators(h=0.003, span=0.6):
    """[(design, worst error of range, us per 3 ms step)] on the accuracy test's command sequence."""
    us = accuracy.commands(h, int(round(span / h)))
    ref = accuracy.reference(us, h, True)
    designs = [(f"Dormand-Prince 5(4), rtol {tol:g}", lambda u, h_, vd, tol=tol: accuracy.run_model(u, h_, vd, tol))
               for tol in (1e-4, 1e-5, 1e-6, 1e-7)]
    designs += [(f"classical RK4, {n} fixed substeps", rk4_model(n)) for n in (3, 6, 12)]
    rows = []
    for name, run in designs:
        seconds, got = best(lambda: run(us, h, True))
        err = accuracy.errors(got, ref, True).max() if np.all(np.isfinite(got)) else math.inf
        rows.append((name, err, seconds / len(us) * 1e6))
    return rows


def plants_alone(plants, repeat=5):
    """{label: us per exchange step} of each plant alone in the master, driven by a sine command (no
    controller), for plants {label: (path, name map)}; the runs take turns and each keeps its best, so that
    the machine's load falls on all alike."""
    signals = {"plant.u": {"type": "sine", "amplitude": 0.5, "frequency": 3.0}}
    best_us = {label: math.inf for label in plants}
    for _ in range(repeat):
        for label, (path, names) in plants.items():
            res = CoSimulation({"plant": path}, [], signals, {}, names=names).run(0.003, SPAN)
            best_us[label] = min(best_us[label], res.loop_s / (len(res.time) - 1) * 1e6)
    return best_us


def sweep_scaling(build_dir, out, runs=24, repeat=2):
    """{worker processes: wall [s]} of `runs` runs of the 4 s design-constant sweep, one worker against all
    cores: the best of `repeat` sweeps each, in turns, on pools whose workers have started and run (a long
    sweep's steady state: a worker's start and first run, about 0.5 s, is paid once a sweep)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from . import sweep
    gains = [500.0 + 250.0 * k for k in range(runs)]
    counts = sorted({1, os.cpu_count() or 1})
    pools = {n: ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn")) for n in counts}
    walls = {n: math.inf for n in counts}
    try:
        for n, pool in pools.items():   # enough runs that every worker, however late it starts, gets some
            sweep.run("design-constant", vary={"controller.K_sigma": (gains * n)[:6 * n]},
                      out_dir=Path(out) / "warm", build_dir=build_dir, executor=pool)
        for _ in range(repeat):
            for n, pool in pools.items():
                t = time.perf_counter()
                sweep.run("design-constant", vary={"controller.K_sigma": gains}, out_dir=Path(out) / f"w{n}",
                          build_dir=build_dir, executor=pool)
                walls[n] = min(walls[n], time.perf_counter() - t)
    finally:
        for pool in pools.values():
            pool.shutdown()
    return walls


def run(build_dir="build", runs=1000, progress=None):
    """Measure everything and return the report's lines; `runs`: the count of the endurance figures;
    progress(done, total, what comes next) before each stage and at the end."""
    builder.ensure_built(build_dir)
    stage = _stages(progress, 11)
    m = measure(build_dir, runs, stage)
    stage("large studies")
    studies.measure(build_dir, m, runs)
    stage("integrator designs")
    lines = [f"hydraulic-vsc bench on {cpu()}, {os.cpu_count()} cores, {platform.python_implementation()} "
             f"{platform.python_version()}; the paper's step test: {SPAN:g} s at 3 ms", ""]
    lines += _speed_lines(m) + _budget_lines(m) + _plant_lines(m) + _endurance_lines(m)
    lines += ["", "integrator designs for the plant (worst error of range against DOP853 at rtol 1e-11, "
              "0.6 s of a command changing every 3 ms; accuracy bar 1e-3):"]
    for name, err, us in integrators():
        lines.append(f"  {name:<40} error {err:9.2e}   {us:6.1f} us per 3 ms step")
    stage("")
    return lines + _table_lines(m) + studies.lines(m, f"{cpu()}, {os.cpu_count()} cores")


def _stages(progress, total):
    """stage(what comes next): progress(stages done, total, what) as each stage begins (a no-op without)."""
    done = [0]

    def stage(what):
        if progress:
            progress(min(done[0], total), total, what)
        done[0] += 1
    return stage


def measure(build_dir, runs, stage=lambda what: None):
    """Every figure bench prints, measured side by side in one process (the ratios are what counts);
    stage(what) is called as each measurement begins."""
    m = SimpleNamespace(runs=runs)
    with tempfile.TemporaryDirectory() as tmp:
        stage("a run process")
        m.whole = whole_process(build_dir, Path(tmp) / "r.csv")
        stage("its imports")
        m.imports, m.top, m.unwanted = endurance.run_imports(build_dir, Path(tmp) / "i.csv")
        stage("the C plant")
        c_plant = yardstick.build("HydraulicPlantC", tmp)
        stage("the stepping loop, its FMI calls and modules")
        first = step_parts(build_dir)
        m.n, res = first["n"], first["res"]
        m.commands, m.native = res["plant.u"][:-1], res.native
        m.isolated, _, _ = loop_per_step(build_dir, isolate=True)
        ours = builder.fmu_path("HydraulicActuator", build_dir)
        m.kernel = FMU(ours, "plant").md.generationTool
        stage("the plants alone")
        alone = plants_alone({"ours": (ours, None), "C": (c_plant, {"plant": {"u": "valve_cmd"}}),
                              "python": (builder.build("HydraulicActuator", Path(tmp) / "python", compiled=False),
                                         None)})
        m.ours_alone, m.c_alone, m.python_alone = alone["ours"], alone["C"], alone["python"]
        stage("the sweep's speed-up")
        m.scaling = sweep_scaling(build_dir, tmp)
        stage(f"{runs} runs in one process")
        m.many = endurance.in_fresh_process("consecutive_runs", runs, str(build_dir))
        stage(f"{runs} runs in a sweep's worker")
        m.worker = endurance.in_fresh_process("sweep_in_one_worker", runs, str(build_dir), str(Path(tmp) / "soak"))
        stage("the stepping loop, its FMI calls and modules again")
        last = step_parts(build_dir)
    # a slow spell of a shared machine (a second or a minute) slows one of the two takes, not both
    m.loop = min(first["loop"], last["loop"])
    m.calls, m.python_calls = ({k: min(first[which][k], last[which][k]) for k in first[which]}
                               for which in ("calls", "python_calls"))
    m.exchanges = first["exchanges"]
    m.plant_us, m.law_us, m.eq22_us = (min(first[k], last[k]) for k in ("plant_us", "law_us", "eq22_us"))
    m.per_step = m.loop / m.n * 1e6
    m.speed_up = m.scaling[1] / m.scaling[max(m.scaling)]
    return m


def _speed_lines(m):
    return [f"whole `hydraulic-vsc run` process: {m.whole:.2f} s = {SPAN / m.whole:.1f}x real time (target 20x)",
            f"  its imports (python -X importtime): {m.imports:.2f} s, numpy {m.top.get('numpy', 0):.2f} s, fmpy "
            f"{m.top.get('fmpy', 0):.2f} s; loaded of {', '.join(endurance.NOT_FOR_RUN)}: "
            f"{', '.join(m.unwanted) or 'none'}",
            f"stepping loop alone (the best of 7 runs at the bench's start and of 7 at its end): {m.loop:.3f} s = "
            f"{SPAN / m.loop:.1f}x real time (target 70x), "
            f"{m.per_step:.0f} us per exchange step, the exchanges in {'C' if m.native else 'Python'} "
            f"(master.native: {native.status()})",
            f"stepping loop with --isolate (each FMU in a worker process): {m.isolated:.3f} s, "
            f"{(m.isolated - m.loop) / m.n * 1e6:.0f} us more per exchange step", ""]


def _budget_lines(m):
    calls = m.calls
    # per step, gauss-seidel: controller setReal, getReal, doStep; plant setReal, getReal, doStep, getReal
    fmi = 2 * calls["setReal"] + 3 * calls["getReal"] + 2 * calls["doStep"]
    rest = m.per_step - fmi - m.law_us
    if "compiled" in m.kernel:   # the module timed here is the Python one: the FMU's kernel is not separable
        plant = [f"  plant integration (the FMU's compiled kernel) and the rest, together  {rest:7.1f} us",
                 f"  (the Python module alone, the no-compiler fallback: {m.plant_us:.1f} us)"]
    else:
        plant = [f"  plant integration (module, Dormand-Prince 5(4), rtol 1e-6)  {m.plant_us:7.1f} us",
                 f"  the rest: the master's bookkeeping, the wrappers' variable access  {rest - m.plant_us:7.1f} us"]
    return ["where an exchange step's time goes (gauss-seidel, two FMUs):",
            f"  control law (module: command, observed values, advance; eq (22) alone {m.eq22_us:.1f})  "
            f"{m.law_us:7.1f} us",
            f"  FMI calls into pythonfmu, {m.exchanges} (7 a step: setReal {calls['setReal']:.1f}, "
            f"getReal {calls['getReal']:.1f}, doStep {calls['doStep']:.1f} us each)  {fmi:7.1f} us",
            f"  (the same calls through the master's Python accessors: setReal {m.python_calls['setReal']:.1f}, "
            f"getReal {m.python_calls['getReal']:.1f}, doStep {m.python_calls['doStep']:.1f} us)", *plant, ""]


def _plant_lines(m):
    cores = max(m.scaling)
    return ["the plant FMU against a plant FMU compiled from C (RK4 at 10 us), each alone in the master:",
            f"  project's plant FMU {m.ours_alone:.0f} us per step, C plant FMU {m.c_alone:.0f} us per step: "
            f"ratio {m.ours_alone / m.c_alone:.2f} (target <= 1.0)",
            f"  its kernel: {m.kernel.partition('plant kernel ')[2] or 'Python'}; the same FMU with the Python "
            f"kernel {m.python_alone:.0f} us per step (compiled / Python {m.ours_alone / m.python_alone:.2f})", "",
            f"sweep of 24 runs of 4 s (design-constant), workers started, best of 2: {m.scaling[1]:.2f} s with 1 "
            f"worker, {m.scaling[cores]:.2f} s with {cores}: speed-up {m.speed_up:.2f} on {cores} cores "
            "(target 1.9)", ""]


def _endurance_lines(m):
    lines = []
    for label, e in ((f"{m.runs} consecutive api.run calls of 0.03 s in one process", m.many),
                     (f"a sweep of {m.runs} runs of 0.3 s (robustness --sample) in one worker", m.worker)):
        lines += [f"{label}:",
                  f"  first {e['block']} runs {e['first_s'] * 1e3:.2f} ms CPU a run (median), last {e['block']} "
                  f"{e['last_s'] * 1e3:.2f} ms: {e['last_s'] / e['first_s']:.3f}x (target within 10 %)",
                  f"  RSS {e['growth_mb']:+.1f} MB ({e['growth_mb'] * 1e3 / e['runs']:.1f} kB a run), sys.path "
                  f"{e['sys_path'][0]} -> {e['sys_path'][1]} entries, sys.modules {e['sys_modules'][0]} -> "
                  f"{e['sys_modules'][1]}"]
    return lines


def _table_lines(m):
    many = m.many
    return ["", "the figures against their targets, as measured above:",
            f"  whole run process             {SPAN / m.whole:6.1f}x real time        target >= 20x",
            f"  stepping loop alone           {SPAN / m.loop:6.1f}x real time        target >= 70x",
            f"  plant FMU / C plant FMU       {m.ours_alone / m.c_alone:6.2f}                    target <= 1.0",
            f"  last / first of {m.runs} runs  {many['last_s'] / many['first_s']:6.3f}, RSS "
            f"{many['growth_mb']:+.1f} MB     target within 10 %, flat",
            f"  sweep speed-up, {max(m.scaling)} cores       {m.speed_up:6.2f}                    target >= 1.9"]
