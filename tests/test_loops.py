"""Algebraic loops under gauss-seidel: found from the declared dependencies (none declared: every input),
solved at each exchange point by iteration, refused with the loop and the time when they do not converge.

Two C FMUs y = a u + b (tests/fmus_c/Feedthrough.c) close a loop with a known solution; the project's plant
with its dependencies left out of its model description closes one with the controller in the paper's loop,
which has no real feedthrough: it must give the declared plant's trajectory."""
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api, store, yardstick
from hydraulic_vsc.master import CoSimulation, RunFailed

HERE = Path(__file__).parent
H, STOP = 0.003, 0.6   # the reference step at 0.1 s
STEP = {"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}}


@pytest.fixture(scope="module")
def feedthrough(tmp_path_factory):
    return yardstick.build("Feedthrough", tmp_path_factory.mktemp("loop"), HERE / "fmus_c")


def without_dependencies(fmu, out):
    """A copy of the FMU whose ModelStructure lists its outputs without dependencies (as many exporters do)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                outputs = re.search(r"<Outputs>.*?</Outputs>", text, re.S).group(0)
                text = text.replace(outputs, re.sub(r'\s+dependencies="[^"]*"', "", outputs))
                assert "dependencies" not in re.search(r"<Outputs>.*?</Outputs>", text, re.S).group(0)
                data = text.encode()
            dst.writestr(item, data)
    return out


@pytest.fixture(scope="module")
def silent_plant(fmu_dir, tmp_path_factory):
    return without_dependencies(fmu_dir / "HydraulicActuator.fmu", tmp_path_factory.mktemp("silent") / "Silent.fmu")


def pair(fmu, a, b, c):
    return CoSimulation({"one": fmu, "two": fmu}, [("one.y", "two.u"), ("two.y", "one.u")],
                        parameters={"one.a": a, "one.b": b, "two.a": c, "two.b": 0.0})


@pytest.mark.parametrize("a,c", [(0.5, 0.8), (-0.7, 0.9), (0.3, -2.0), (0.999, 1.0), (-0.99, 1.0), (2.0, 0.8)])
def test_a_loop_of_two_feedthrough_fmus_takes_its_closed_form_solution(feedthrough, a, c):
    """|a c| near 1 is where a stop on the last pass's change alone is 1 / (1 - |a c|) times less accurate
    than the tolerance; |a c| > 1 is where plain iteration diverges: the Aitken step solves both."""
    b = 2.0
    res = pair(feedthrough, a, b, c).run(0.1, 1.0)
    y1 = b / (1 - a * c)
    assert np.abs(res["one.y"] - y1).max() <= 1e-10 * abs(y1)   # the loop's tolerance, 1e-10 relative
    assert np.abs(res["two.y"] - c * y1).max() <= 1e-10 * abs(y1)
    (loop, passes), = res.loops
    assert loop == "one, two (one.y -> two.u, two.y -> one.u)"
    # plain iteration would take log(1e-10) / log|a c| passes (23000 for 0.999): the extrapolation, exact for a
    # linear loop once its first iterate lies in the loop's range, makes it two rounds of two passes and one more
    assert passes <= 5


def test_a_loop_that_does_not_converge_fails_naming_loop_and_time(feedthrough, tmp_path):
    with pytest.raises(RunFailed) as e:
        pair(feedthrough, 1.0, 1.0, 1.0).run(0.1, 1.0)   # y1 = u1 + 1, u1 = y1: no solution
    assert str(e.value).startswith("algebraic loop one, two (one.y -> two.u, two.y -> one.u) did not converge "
                                   "at t = 0 s: a relative change of")
    assert "after 100 passes" in str(e.value) and len(e.value.results.time) == 0
    # the same through the CLI: one line, exit status 1, the loop settings from the scenario
    sc = tmp_path / "loop.json"
    shutil.copy(feedthrough, tmp_path / "Feedthrough.fmu")
    sc.write_text('{"fmus": {"one": "Feedthrough.fmu", "two": "Feedthrough.fmu"}, "connections": '
                  '[["one.y", "two.u"], ["two.y", "one.u"]], "parameters": {"one.a": 1, "one.b": 1, "two.a": 1}, '
                  '"step": 0.1, "stop_time": 1, "loop_passes": 7}')
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", str(sc), "--out", str(tmp_path / "r.csv")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert "did not converge at t = 0 s" in done.stderr and "after 7 passes" in done.stderr


def closed_loop(fmu_dir, plant, coupling="gauss-seidel", **kw):
    sc = api.load_scenario()
    sc.signals = STEP
    return api.run(sc, swap={"plant": str(plant)}, step=H, stop_time=STOP, coupling=coupling, build_dir=fmu_dir, **kw)


def assert_same(a, b, rel=1e-12):
    for name in a.columns:
        scale = max(np.ptp(a[name]), 1e-300)
        assert np.abs(a[name] - b[name]).max() <= rel * scale, name


def test_a_plant_silent_on_dependencies_gives_the_declared_plants_trajectory(fmu_dir, silent_plant):
    declared = closed_loop(fmu_dir, fmu_dir / "HydraulicActuator.fmu")
    silent = closed_loop(fmu_dir, silent_plant)
    assert np.ptp(declared["plant.F"]) > 20, "the reference step must move the force"
    assert declared.loops == []
    (loop, passes), = silent.loops
    assert loop.startswith("controller, plant (") and "controller.u -> plant.u" in loop
    assert passes == 2   # the first pass finds u_k; the second confirms the plant's outputs do not move
    assert_same(silent, declared)
    # stated in a scenario or on the command line, the iteration is skipped: the same numbers again
    stated = closed_loop(fmu_dir, silent_plant, feedthrough={"plant": "none"})
    assert stated.loops == []
    assert_same(stated, declared)
    # jacobi is as it was: a step of delay, whatever the dependencies
    assert_same(closed_loop(fmu_dir, silent_plant, "jacobi"), closed_loop(fmu_dir, fmu_dir / "HydraulicActuator.fmu", "jacobi"))


def test_the_summary_names_the_loop(silent_plant, fmu_dir, tmp_path):
    args = [sys.executable, "-m", "hydraulic_vsc.cli", "run", "--plant", str(silent_plant), "--stop-time", "0.03",
            "--build-dir", str(fmu_dir), "--out", str(tmp_path / "r.csv")]
    done = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "algebraic loop controller, plant (plant.F -> controller.F" in done.stdout
    assert "in at most 1 pass(es)" in done.stdout   # before the reference step nothing changes: one pass
    done = subprocess.run(args + ["--feedthrough", "plant=none"], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0 and "algebraic loop" not in done.stdout, done.stderr


def test_libcosim_runs_the_silent_plants_loop(silent_plant, fmu_dir):
    """libcosim's fixed-step algorithm is Jacobi and reads no dependencies: with the silent plant it must
    agree with our jacobi run, as it does with the declared plant (test_libcosim)."""
    pytest.importorskip("libcosimpy")
    from test_libcosim import N, T_STEP, libcosim_run
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": T_STEP, "initial": 0.0, "final": 1000.0}}
    sc.fmus = {"controller": str(fmu_dir / "VSCForceController.fmu"), "plant": str(silent_plant)}
    theirs, names = libcosim_run(sc)
    ours = api.run(sc, coupling="jacobi", stop_time=N * H)
    mine = np.column_stack([ours[f"plant.{n}"][1:N + 1] for n in names])
    assert np.ptp(mine[:, 0]) > 20
    assert (np.abs(mine - theirs).max(axis=0) / np.ptp(mine, axis=0)).max() < 1e-9


def test_a_sweep_takes_the_feedthrough_and_tolerance(silent_plant, fmu_dir, tmp_path):
    from hydraulic_vsc import sweep
    sc = api.load_scenario()
    sc.signals, sc.stop_time = STEP, 0.2
    rows, _ = sweep.run(sc, vary={"controller.K_sigma": [2000.0, 3000.0]}, swap={"plant": str(silent_plant)},
                        build_dir=fmu_dir, out_dir=tmp_path / "s", workers=1, feedthrough={"plant": "none"},
                        tolerance=1e-6, keep=store.Keep(["plant.F"]))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    direct = api.run(sc, set={"controller.K_sigma": 3000.0}, build_dir=fmu_dir)
    assert np.array_equal(store.read_results(tmp_path / "s" / rows[1]["file"])["plant.F"], direct["plant.F"])


@pytest.fixture(scope="module")
def silent_c_plant(c_plant, tmp_path_factory):
    return without_dependencies(c_plant, tmp_path_factory.mktemp("silent_c") / "SilentC.fmu")


def test_the_c_plant_silent_on_dependencies_gives_its_declared_trajectory(c_plant, silent_c_plant, fmu_dir, tmp_path):
    from test_interop import c_scenario
    def run(plant):
        sc = c_scenario(plant, tmp_path)
        sc.parameters.pop("plant.valve_dynamics")   # the base's, for the project's plant
        return api.run(sc, stop_time=0.8, build_dir=fmu_dir)
    declared, silent = run(c_plant), run(silent_c_plant)
    assert declared.loops == [] and [passes for _, passes in silent.loops] == [2]
    assert np.ptp(declared["controller.F"]) > 100
    assert_same(silent, declared)


@pytest.mark.parametrize("which", ["python", "c"])
def test_a_silent_plant_alone_equals_fmpy(which, silent_plant, silent_c_plant, tmp_path):
    """Each silent plant alone, its command from a table with a jump, against fmpy.simulate_fmu: the plants'
    outputs are states, so fmpy's recording before the next inputs does not shift them."""
    from fmpy import simulate_fmu
    fmu, u = (silent_plant, "u") if which == "python" else (silent_c_plant, "valve_cmd")
    table = tmp_path / "in.csv"
    table.write_text(f"time,{u}\n0,0\n0.06,0\n0.06,4\n0.15,-2\n0.3,1\n")
    ours = api.run(api.fmu_scenario(fmu, table), stop_time=0.3, step=H)
    signals = np.genfromtxt(table, delimiter=",", names=True)
    outputs = [n.split(".", 1)[1] for n in ours.columns if n.split(".", 1)[1] != u]
    theirs = simulate_fmu(str(fmu), start_time=0.0, stop_time=0.3, output_interval=H, input=signals, output=outputs)
    assert len(theirs) == len(ours.time) == 101 and len(outputs) >= 5
    for name in outputs:
        mine = ours[f"{fmu.stem}.{name}"]
        assert np.abs(mine - theirs[name]).max() <= 1e-12 * max(np.ptp(theirs[name]), 1e-300), name
    assert np.ptp(ours[f"{fmu.stem}.{outputs[0]}"]) > 0
