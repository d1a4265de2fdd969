"""The generic master with small FMUs whose discrete-time answers are worked by hand."""
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import build
from hydraulic_vsc.master import CoSimulation, CosimError, RunFailed
from hydraulic_vsc.hvsc_spec.signals import make_signal

HERE = Path(__file__).parent


@pytest.fixture(scope="session")
def small(tmp_path_factory):
    out, stage = tmp_path_factory.mktemp("small"), tmp_path_factory.mktemp("stage")
    extra = [str(build.stage_package(stage, "hvsc_tests"))]   # the project's wrapper helpers, one package
    for name in ("TestIntegrator", "TestGain", "TestFailing"):
        shutil.copy(HERE / "fmus" / f"{name}.py", stage)
        subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / f"{name}.py"),
                        "-d", str(out), *extra], check=True, capture_output=True, cwd=out)
    return {n: out / f"Test{n.capitalize()}.fmu" for n in ("integrator", "gain", "failing")}


def loop(small, **kw):
    return CoSimulation({"int": small["integrator"], "gain": small["gain"]},
                        [("int.y", "gain.x"), ("gain.y", "int.u")], parameters={"gain.k": -2.0}, **kw)


def test_gauss_seidel_has_no_delay(small):
    h, n = 0.01, 50
    res = loop(small).run(h, n * h, coupling="gauss-seidel")
    assert np.array_equal(res.time, h * np.arange(n + 1))          # t_k = t0 + k h, not accumulated
    expected = (1 - 2.0 * h) ** np.arange(n + 1)                   # y_(k+1) = y_k + h (-2 y_k)
    assert np.allclose(res["int.y"], expected, rtol=1e-12)
    assert np.allclose(res["gain.y"], -2.0 * expected, rtol=1e-12)  # row k: the u_k that drives [t_k, t_k+h)
    assert np.array_equal(res["int.u"], res["gain.y"])


def test_jacobi_delays_feedthrough_by_one_step(small):
    h, n = 0.01, 50
    res = loop(small).run(h, n * h, coupling="jacobi")
    y = [1.0, 1.0]                        # the gain's output after initialization is k * x_start = 0
    for _ in range(n - 1):
        y.append(y[-1] - 2.0 * h * y[-2])  # y_(k+1) = y_k + h (-2 y_(k-1))
    assert np.allclose(res["int.y"], y, rtol=1e-12)


def test_order_follows_feedthrough_not_listing(small):
    sim = CoSimulation({"gain": small["gain"], "int": small["integrator"]},
                       [("int.y", "gain.x"), ("gain.y", "int.u")])
    assert sim.feedthrough_order() == ["gain", "int"]
    sim = CoSimulation({"int": small["integrator"], "gain": small["gain"]},
                       [("int.y", "gain.x"), ("gain.y", "int.u")])
    assert sim.feedthrough_order() == ["gain", "int"]


def test_failing_fmu_stops_with_its_message_and_keeps_rows(small):
    sim = CoSimulation({"f": small["failing"]}, parameters={"f.mode": 2})
    with pytest.raises(RunFailed) as e:
        sim.run(0.01, 1.0)
    msg = str(e.value)
    assert msg.startswith("f: doStep returned fatal at t = 0.05 s") and "boom at 0.06" in msg  # the step from 0.05
    res = e.value.results
    assert not res.complete and len(res.time) == 6 and np.allclose(res["f.t"], res.time)


def test_a_pythonfmu_step_returning_false_asks_to_end_the_simulation(small):
    """pythonfmu answers fmi2Discard with fmi2Terminated true (and fmi2LastSuccessfulTime its time, 0.05)
    when do_step returns False: by FMI 2.0 a request to end the simulation, which ends the run normally, as
    fmpy's simulate_fmu ends it; the FMU's own message stays in its log."""
    res = CoSimulation({"f": small["failing"]}, parameters={"f.mode": 1}).run(0.01, 1.0)
    assert res.complete and res.stopped == ("f", 0.05) and len(res.time) == 6 and np.allclose(res["f.t"], res.time)
    assert ("ERROR", "cannot step to 0.06") in res.log["f"]


@pytest.mark.parametrize("connections,pattern", [
    ([("int.y", "gain.nope")], "no variable 'nope'"),
    ([("int.u", "gain.x")], "int.u is input, expected output"),
    ([("int.y", "gain.x"), ("gain.y", "gain.x")], "driven twice"),
    ([("nobody.y", "gain.x")], "no FMU instance 'nobody'"),
])
def test_bad_connections(small, connections, pattern):
    with pytest.raises(CosimError, match=pattern):
        CoSimulation({"int": small["integrator"], "gain": small["gain"]}, connections)


@pytest.mark.parametrize("args,pattern", [((0.0, 1.0), "step must be > 0"), ((-0.1, 1.0), "step must be > 0"),
                                          ((0.01, -1.0), "must be after start"), ((float("nan"), 1.0), "finite"),
                                          ((2.0, 1.0), "longer than")])
def test_bad_time_grid(small, args, pattern):
    with pytest.raises(CosimError, match=pattern):
        loop(small).run(*args)


def test_signals_by_hand(tmp_path):
    (tmp_path / "t.csv").write_text("time,value\n0,0\n1,10\n3,-10\n")
    step = make_signal({"type": "step", "time": 5, "initial": 0, "final": 1000}, "s")
    ramp = make_signal({"type": "ramp", "start_time": 1, "duration": 2, "final": 4}, "r")
    sine = make_signal({"type": "sine", "amplitude": 2, "frequency": 0.25, "offset": 1, "start_time": 1}, "w")
    lin = make_signal({"type": "table", "file": "t.csv"}, "t", tmp_path)
    hold = make_signal({"type": "table", "file": "t.csv", "interpolation": "hold"}, "t", tmp_path)
    assert [step(4.999), step(5.0)] == [0.0, 1000.0]
    assert [ramp(0.5), ramp(2.0), ramp(9.0)] == [0.0, 2.0, 4.0]
    assert [sine(0.0), sine(2.0)] == [1.0, pytest.approx(3.0)]
    assert [lin(0.5), lin(2.0), lin(9.0)] == [5.0, 0.0, -10.0]
    assert [hold(0.5), hold(2.0), hold(-1.0)] == [0.0, 10.0, 0.0]
    for spec, pattern in (({"type": "pulse"}, "needs a 'type'"), ({"type": "step", "time": 1}, "needs 'final'"),
                          ({"type": "step", "time": "x", "final": 1}, "finite number"),
                          ({"type": "step", "time": 1, "final": 1, "extra": 2}, "unknown key"),
                          ({"type": "table", "file": "missing.csv"}, "cannot read table")):
        with pytest.raises(ValueError, match=pattern):
            make_signal(spec, "s", tmp_path)


def test_real_time_paces_the_loop_and_counts_overruns(small):
    """Paced, 0.3 s of simulated time takes at least 0.3 s of wall time; at a 10 us step, which two FMUs
    cannot keep (about 60 us an exchange), exchanges fall behind and are counted."""
    paced = loop(small).run(0.01, 0.3, real_time=True)
    assert paced.loop_s >= 0.3 - 1e-3
    free = loop(small).run(0.01, 0.3)
    assert free.loop_s < 0.1 and free.overruns == 0
    assert np.array_equal(paced["int.y"], free["int.y"])
    behind = loop(small).run(1e-5, 0.02, real_time=True)
    assert behind.overruns > 100 and behind.worst_late_s > 1e-5


@pytest.mark.parametrize("member", ["../escaped.txt", "/tmp/escaped.txt", "resources\\..\\..\\escaped.txt"])
def test_an_fmu_whose_member_climbs_out_is_refused(small, tmp_path, member):
    """Zip slip in an FMU: refused when the FMU is unzipped, before any of its code runs; nothing is written."""
    import zipfile
    bad = tmp_path / "deep" / "TestGain.fmu"
    bad.parent.mkdir()
    with zipfile.ZipFile(small["gain"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            dst.writestr(item, src.read(item))
        dst.writestr(member, "x")
    with pytest.raises(CosimError, match="which points outside the archive"):
        CoSimulation({"g": bad}).run(0.01, 0.1)
    assert not (tmp_path / "escaped.txt").exists() and not Path("/tmp/escaped.txt").exists()


@pytest.mark.parametrize("text,message", [
    ("", "table .*t.csv is empty: it needs a header row"),
    ("# only a comment\n", "table .*t.csv is empty"),
    ("u,time\n0,1\n1,2\n", r"table .*t.csv: its header must be time, then a name per column \(got u,time\)"),
    ("time\n0\n", r"its header must be time, then a name per column \(got time\)"),
    ("time,value\n", "table .*t.csv has a header and no rows"),
    ("time,value\n0,1\n1\n", "row 2 after the header has 1 values, the header 2 names"),
    ("time,value\n0,x\n", "cannot read table .*t.csv: could not convert string to float: 'x'"),
])
def test_a_bad_table_is_a_one_line_error_naming_the_file(tmp_path, text, message):
    (tmp_path / "t.csv").write_text(text)
    with pytest.raises(ValueError, match=message) as e:
        make_signal({"type": "table", "file": "t.csv"}, "s", tmp_path)
    assert "\n" not in str(e.value) and str(e.value).startswith("signal s: ")
