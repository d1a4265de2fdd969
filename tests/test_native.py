"""The exchanges made in C (master.native) against the same exchanges made in Python (HVSC_NATIVE=0): the same
FMI calls with the same values, so every number, error message and stop must be the same, to the bit; and the
runs the C loop does not take run in Python."""
import shutil
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api, yardstick
from hydraulic_vsc.master import CoSimulation, RunFailed, native
from test_fmi_standard import pythonfmu3_build

HERE = Path(__file__).parent


def both(monkeypatch, run):
    """(C, Python): run() with the exchanges in C, then in Python; its Results or the RunFailed it raised."""
    out = []
    for mode in ("1", "0"):
        monkeypatch.setenv("HVSC_NATIVE", mode)
        try:
            out.append(run())
        except RunFailed as e:
            out.append(e)
    return out


def assert_same(a, b):
    """Two Results (or two RunFailed) equal to the bit: rows, times, how they ended, the FMUs' logs."""
    if isinstance(a, RunFailed) or isinstance(b, RunFailed):
        assert type(a) is type(b) and str(a) == str(b)
        a, b = a.results, b.results
    assert list(a) == list(b)
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert (a.complete, a.error, a.stopped, a.log) == (b.complete, b.error, b.stopped, b.log)


@pytest.mark.parametrize("scenario", ["baseline", "rig-targets", "rig-adaptive", "design-jacobi",
                                      "faults/supply-drop", "faults/force-noise", "faults/valve-sticking"])
def test_the_shipped_scenarios_give_the_same_numbers_in_c_and_python(monkeypatch, fmu_dir, scenario):
    """Both couplings, structures 1-3, the rig's sensor FMU and its noise, events between the C loop's stretches
    (a supply drop, a valve sticking and freed), runs longer than a stretch (500 exchanges); whole runs, each
    with its force step."""
    fast, slow = both(monkeypatch, lambda: api.run(scenario, build_dir=fmu_dir))
    assert fast.native and not slow.native
    assert np.ptp(fast["plant.F"]) > 500   # the step was taken
    assert_same(fast, slow)


def test_the_fmi3_editions_give_the_same_numbers_in_c_and_python(monkeypatch, fmu_dir, fmu3_dir):
    swap = {"plant": str(fmu3_dir / "HydraulicActuator3.fmu"), "controller": str(fmu3_dir / "VSCForceController3.fmu")}
    fast, slow = both(monkeypatch, lambda: api.run("rig-targets", swap=swap, build_dir=fmu_dir))
    assert fast.native and not slow.native
    assert_same(fast, slow)


def test_a_scaled_connection_rounds_as_python_does(monkeypatch, fmu_dir):
    """dest = factor * source + offset, computed in C with no fused multiply-add: Python's own rounding."""
    scale = {"controller.F": (1.0 / 3.0, 0.1)}
    fast, slow = both(monkeypatch, lambda: api.run("design-jacobi", scale=scale, stop_time=1.0, build_dir=fmu_dir))
    assert fast.native and np.ptp(fast["plant.F"]) > 500
    assert_same(fast, slow)
    expected = [1.0 / 3.0 * f + 0.1 for f in fast["plant.F"].tolist()]
    assert fast["controller.F"].tolist() == expected


def test_a_streamed_csv_is_the_same_file(monkeypatch, fmu_dir, tmp_path):
    """The sink gets the rows in the C loop's stretches, and the file is the Python loop's byte for byte."""
    files = [tmp_path / "c.csv", tmp_path / "py.csv"]
    paths = iter(files)
    both(monkeypatch, lambda: api.run("faults/supply-drop", stop_time=2.0, build_dir=fmu_dir, stream_to=next(paths)))
    assert files[0].read_bytes() == files[1].read_bytes()


@pytest.mark.parametrize("mode", [1, 2, 3, 6])
def test_a_failing_fmu_fails_the_same_way(monkeypatch, faulty, mode):
    """doStep returning discard, error and fatal at t = 0.05 s, and an output that is NaN from 0.06 s: the same
    message and the same rows before it."""
    fast, slow = both(monkeypatch, lambda: CoSimulation({"f": faulty}, parameters={"f.mode": mode}).run(0.01, 1.0))
    assert isinstance(fast, RunFailed) and fast.results.native
    assert_same(fast, slow)


@pytest.fixture(scope="module")
def stop_fmus(tmp_path_factory):
    """Stop (FMI 2.0, C) and Stop3 (FMI 3.0, pythonfmu3) without their step counts: Integer outputs, which the
    C loop leaves to Python, so that the stop is the C loop's."""
    pytest.importorskip("pythonfmu3")
    out = tmp_path_factory.mktemp("stop")
    shutil.copy(HERE / "fmus_c" / "Stop.c", out)
    xml = (HERE / "fmus_c" / "Stop.xml").read_text()
    count = next(line for line in xml.splitlines() if 'name="count"' in line)
    (out / "Stop.xml").write_text(xml.replace(count + "\n", "").replace('<Unknown index="4" dependencies=""/>', ""))
    # named apart: fmpy, in this process too, would take the other Stop3's module from sys.modules
    script = (HERE / "fmus" / "Stop3.py").read_text().replace("Stop3", "StopReal3")
    count = next(line for line in script.splitlines() if '"count"' in line)
    (out / "StopReal3.py").write_text(script.replace(count + "\n", ""))
    return {"Stop": yardstick.build("Stop", out, out), "Stop3": pythonfmu3_build("StopReal3", out, out)}


@pytest.mark.parametrize("name,stop_at", [("Stop", 0.7), ("Stop", 0.75), ("Stop3", 0.7)])
def test_an_fmu_that_asks_to_stop_stops_the_same_way(monkeypatch, stop_fmus, name, stop_at):
    """FMI 2.0's discard with fmi2Terminated (on the grid and off it) and FMI 3.0's terminateSimulation."""
    signals = {f"{name}.u": {"type": "sine", "amplitude": 1.0, "frequency": 1.0}}
    fast, slow = both(monkeypatch, lambda: CoSimulation({name: stop_fmus[name]}, signals=signals,
                                                        parameters={f"{name}.stop_at": stop_at}).run(0.1, 1.0))
    assert fast.native and fast.stopped == (name, pytest.approx(stop_at, abs=1e-12))
    assert_same(fast, slow)


def test_an_integer_output_runs_in_python(monkeypatch, tmp_path):
    monkeypatch.setenv("HVSC_NATIVE", "1")
    system = CoSimulation({"s": yardstick.build("Stop", tmp_path, HERE / "fmus_c")})
    for _ in range(2):   # the second run, as the first, whatever the first left kept
        res = system.run(0.1, 0.5)
        assert res.complete and not res.native


def test_runs_the_c_loop_does_not_take_run_in_python(monkeypatch, fmu_dir, faulty, tmp_path):
    """FMUs in worker processes, paced runs and algebraic loops."""
    monkeypatch.setenv("HVSC_NATIVE", "1")
    assert CoSimulation({"f": faulty}, parameters={"f.mode": 0}).run(0.01, 0.1).native
    assert not CoSimulation({"f": faulty}, parameters={"f.mode": 0}, isolate=True).run(0.01, 0.1).native
    assert not api.run(stop_time=0.1, build_dir=fmu_dir, real_time=True).native
    loop = yardstick.build("Feedthrough", tmp_path, HERE / "fmus_c")
    res = CoSimulation({"one": loop, "two": loop}, [("one.y", "two.u"), ("two.y", "one.u")],
                       parameters={"one.a": 0.5, "one.b": 1.0, "two.a": 0.5}).run(0.1, 0.3)
    assert res.loops and not res.native


def test_without_gcc_the_loop_runs_in_python(monkeypatch, fmu_dir):
    monkeypatch.setattr(native, "_LIBRARY", {})
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    assert native.status() == "no gcc"
    res = api.run(stop_time=0.3, build_dir=fmu_dir)
    assert res.complete and not res.native


def test_a_kept_plan_gives_each_run_of_a_reused_system_its_own_numbers(monkeypatch, fmu_dir):
    """A sweep's worker keeps its system and resets its instances: the C plan made for the first run serves
    the next ones (other parameters, the other coupling), each equal to the Python loop's run."""
    sc = api.load_scenario("design-jacobi")
    fmus = api.resolve_fmus(sc, None, fmu_dir)
    system = api.system_of(sc, fmus)
    system.keep_instances(list(fmus))
    try:
        def run(coupling):
            for fmu in system.fmus.values():
                fmu.log.clear()   # as the worker does: each run's results carry its own log
            return system.run(sc.step, 1.0, coupling=coupling)
        runs = []
        for K_sigma, coupling in ((2000.0, "jacobi"), (900.0, "jacobi"), (900.0, "gauss-seidel"), (2000.0, "jacobi")):
            system.parameters = system.checked({**sc.parameters, "controller.K_sigma": K_sigma})
            fast, slow = both(monkeypatch, lambda: run(coupling))
            assert fast.native
            assert_same(fast, slow)
            runs.append(fast)
        assert not np.array_equal(runs[0]["plant.F"], runs[1]["plant.F"])
        assert_same(runs[0], runs[3])
    finally:
        system.close()


def test_a_damaged_library_in_the_cache_is_made_again(monkeypatch, tmp_path, fmu_dir):
    """A file cut short (a full disk, a killed compile that was not this code's) is compiled again."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(native, "_LIBRARY", {})
    made = native.compiled_path(tmp_path / "hydraulic-vsc")
    made.parent.mkdir()
    made.write_bytes(b"cut short")
    assert native.status() == "compiled" and made.stat().st_size > 1000
    assert api.run(stop_time=0.3, build_dir=fmu_dir).native
