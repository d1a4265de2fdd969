"""The master to the letter of FMI 2.0 and 3.0, with FMUs of our own (tests/fmus_c, tests/fmus): an FMU's
request to end the simulation ends the run normally; Int64 and UInt64 exact in and out of a table; FMI 3.0
arrays recorded, driven, set and connected element by element; String and Binary table columns refused by
name. Each single-FMU run goes through `hydraulic-vsc run --fmu` and is compared with fmpy.simulate_fmu
output by output, to 1e-12 of range (a scale of max(range, max |value|)).

fmpy records a step's outputs before it sets the next inputs: an output that depends directly on an input
shows the input of the row before in fmpy (row k there is row k - 1 here); an output computed in doStep from
the inputs held over the step is the same row for row in both."""
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from hydraulic_vsc import api, sweep, yardstick

HERE = Path(__file__).parent
TABLE = "time,u\n0,1\n0.5,1\n0.5,2\n1,2\n"


def cli_run(folder, fmu, *args):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--fmu", str(fmu), *args],
                          capture_output=True, text=True, cwd=folder)


def assert_close(ours, theirs, name):
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    assert ours.shape == theirs.shape, (name, ours, theirs)
    scale = max(np.ptp(theirs), abs(theirs).max(), 1e-300)
    assert np.abs(ours - theirs).max() <= 1e-12 * scale, (name, ours, theirs)


def pythonfmu3_build(name, out, sources=HERE / "fmus"):
    """out/NAME.fmu built by pythonfmu3 from sources/NAME.py."""
    pytest.importorskip("pythonfmu3")
    if Path(sources) != Path(out):
        shutil.copy(Path(sources) / f"{name}.py", out)
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(out / f"{name}.py"), "-d", str(out)],
                   check=True, capture_output=True, cwd=out)
    return out / f"{name}.fmu"


@pytest.fixture(scope="module")
def stop_fmus(tmp_path_factory):
    """Stop.fmu (FMI 2.0, C: fmi2Discard with fmi2Terminated, at fmi2LastSuccessfulTime = stop_at) and
    Stop3.fmu (FMI 3.0, pythonfmu3: terminateSimulation from the step that reaches stop_at)."""
    out = tmp_path_factory.mktemp("stop")
    return {"Stop": yardstick.build("Stop", out, HERE / "fmus_c"), "Stop3": pythonfmu3_build("Stop3", out)}


@pytest.mark.parametrize("name,stop_at,isolate", [("Stop", 0.7, False), ("Stop", 0.75, False), ("Stop", 0.7, True),
                                                  ("Stop3", 0.7, False)])
def test_an_fmu_that_asks_to_stop_ends_the_run_normally(stop_fmus, tmp_path, name, stop_at, isolate):
    """Exit 0, every row up to and including the time it ended at (0.75 is off the 0.1 s grid: FMI 2.0's
    fmi2LastSuccessfulTime, where fmpy records its last row too), the summary and the CSV naming it; the
    same rows as simulate_fmu, output by output (y and count are computed in doStep: no offset)."""
    table = tmp_path / f"{name}_in.csv"
    table.write_text(TABLE)
    done = cli_run(tmp_path, stop_fmus[name], "--input", str(table), "--step", "0.1", "--set",
                   f"{name}.stop_at={stop_at}", "--out", "out.csv", *(["--isolate"] if isolate else []))
    assert done.returncode == 0, done.stderr
    assert f"stopped by {name} at t = {stop_at:g} s" in done.stdout
    ours = api.read_csv(tmp_path / "out.csv")
    assert ours.stopped == (name, pytest.approx(stop_at, abs=1e-12))
    assert (tmp_path / "out.csv").read_text().splitlines()[-1] == f"# stopped by {name} at t = {stop_at:g} s"
    theirs = simulate_fmu(str(stop_fmus[name]), stop_time=1.0, output_interval=0.1, start_values={"stop_at": stop_at},
                          input=np.genfromtxt(table, delimiter=",", names=True), output=["y", "count"])
    assert_close(ours.time, theirs["time"], "time")
    assert ours.time[-1] == pytest.approx(stop_at, abs=1e-12)
    for output in ("y", "count"):
        assert_close(ours[f"{name}.{output}"], theirs[output], output)
    # by hand: y integrates u (1 up to 0.5, then 2) up to stop_at; count is one a step
    assert ours[f"{name}.y"][-1] == pytest.approx(0.5 + 2 * (stop_at - 0.5), abs=1e-12)
    assert ours[f"{name}.count"][-1] == len(ours.time) - 1


def test_a_sweep_records_a_stopped_run_as_ok(stop_fmus, tmp_path):
    table = tmp_path / "Stop_in.csv"
    table.write_text(TABLE)
    sc = api.fmu_scenario(stop_fmus["Stop"], table)
    from hydraulic_vsc import store
    rows, _ = sweep.run(sc, vary={"Stop.stop_at": [0.45, 2.0]}, out_dir=tmp_path / "s", workers=1,
                        keep=store.Keep("all", "csv"))
    assert [r["status"] for r in rows] == ["ok (stopped by Stop at t = 0.45 s)", "ok"]
    kept = api.read_csv(tmp_path / "s" / rows[0]["file"])
    assert kept.time[-1] == pytest.approx(0.45) and kept.stopped == ("Stop", 0.45)
    assert sweep.succeeded(rows[0]["status"]) and not sweep.succeeded("failed")


def test_an_early_return_the_master_did_not_allow_fails_the_run(stop_fmus, tmp_path, monkeypatch):
    """FMI 3.0: earlyReturn is allowed only if the importer allowed it at instantiation; this master does not
    (its grid is fixed), so a step that returns early is an error, as in fmpy and fmusim."""
    from hydraulic_vsc.master import CoSimulation, CosimError
    from hydraulic_vsc.master import fmu as fmu_module
    sim = CoSimulation({"a": stop_fmus["Stop3"]})
    real = fmu_module.FMU._returned3
    monkeypatch.setattr(fmu_module.FMU, "_returned3",
                        lambda self, t, h, terminate, early, last: real(self, t, h, terminate, True, t + h / 2))
    with pytest.raises(CosimError, match="a: doStep returned early at t = 0.65 s .*earlyReturnAllowed false"):
        sim.run(0.1, 1.0)


I64, U64 = (-2**63, 2**63 - 1), (0, 2**64 - 1)
# the extremes of Int64 and UInt64, jumping at 0.3 s, and an array input u (Float64[2]) in the cross-check's
# form, its elements space-separated in one cell (as fmpy.util.read_csv and fmusim read it)
WIDE = (f"time,i,n,u\n0,{I64[1]},{U64[1]},1 2\n0.3,{I64[1]},{U64[1]},1 2\n0.3,{I64[0]},{U64[0]},-1 0.5\n"
        f"1,{I64[0]},{U64[0]},3 4\n")


@pytest.fixture(scope="module")
def wide3(tmp_path_factory):
    """Wide3.fmu (FMI 3.0, pythonfmu3): Int64 i and UInt64 n held into i_out, n_out; arrays u, gain, y, z."""
    return pythonfmu3_build("Wide3", tmp_path_factory.mktemp("wide3"))


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast")   # fmpy's own, casting 2**64 - 1
def test_64_bit_extremes_and_an_array_against_fmpy(wide3, tmp_path):
    """Through `run --fmu`: every Int64 and UInt64 extreme reaches the FMU and comes back exactly (the CSV
    has all digits); the array u is driven from its cells, gain set whole with --set, y and z recorded one
    column an element. Against simulate_fmu: z (computed in doStep) row for row, y (on u directly) a row
    apart. fmpy itself is wrong for 64-bit integers: it reads table cells as float64 and casts them,
    so 2**63 - 1 reaches the FMU as -2**63 and 2**64 - 1 as 0; it is compared where it holds them."""
    from fmpy.util import read_csv
    table = tmp_path / "Wide3_in.csv"
    table.write_text(WIDE)
    done = cli_run(tmp_path, wide3, "--input", str(table), "--step", "0.1", "--set", "Wide3.gain=2 3", "--out", "w.csv")
    assert done.returncode == 0, done.stderr
    lines = (tmp_path / "w.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header == ["time", "Wide3.i", "Wide3.n", "Wide3.u[1]", "Wide3.u[2]", "Wide3.i_out", "Wide3.n_out",
                      "Wide3.y[1]", "Wide3.y[2]", "Wide3.y[3]", "Wide3.z[1]", "Wide3.z[2]"]
    cells = {name: [line.split(",")[k] for line in lines[1:]] for k, name in enumerate(header)}
    held = [str(I64[1])] * 3 + [str(I64[0])] * 8, [str(U64[1])] * 3 + [str(U64[0])] * 8
    assert cells["Wide3.i"] == held[0] and cells["Wide3.n"] == held[1]
    assert cells["Wide3.i_out"] == ["0"] + held[0][:-1] and cells["Wide3.n_out"] == ["0"] + held[1][:-1]
    ours = api.read_csv(tmp_path / "w.csv")
    theirs = simulate_fmu(str(wide3), stop_time=1.0, output_interval=0.1, input=read_csv(table),
                          start_values={"gain": "2 3"}, output=["y", "z", "i_out", "n_out"])
    jump = 4   # fmpy steps to the jump at 0.3 s, where both grids have a row: the first row after it
    assert_close(ours.time, theirs["time"], "time")
    for k in (1, 2):
        assert_close(ours[f"Wide3.z[{k}]"], theirs["z"][:, k - 1], f"z[{k}]")
    for k in (1, 2, 3):
        assert_close(ours[f"Wide3.y[{k}]"][:-1], theirs["y"][1:, k - 1], f"y[{k}]")
    assert list(theirs["i_out"][1:jump]) == [I64[0]] * 3 and list(theirs["n_out"][1:jump]) == [0] * 3  # wrapped
    assert list(theirs["i_out"][jump:]) == [I64[0]] * 7 and list(theirs["n_out"][jump:]) == [0] * 7
    # by hand: y = [2 u1, 3 u2, u1 + u2] at once
    u = np.column_stack([ours["Wide3.u[1]"], ours["Wide3.u[2]"]])
    assert np.allclose(np.column_stack([ours[f"Wide3.y[{k}]"] for k in (1, 2, 3)]),
                       np.column_stack([2 * u[:, 0], 3 * u[:, 1], u.sum(axis=1)]), rtol=0, atol=1e-12)


def test_64_bit_extremes_out_of_a_table_and_one_beyond_refused(wide3, tmp_path):
    """--set and a scenario's constant signal give the extremes exactly; a table or --set one beyond either
    end is refused with a one-line message naming the column or variable, before any run."""
    from hydraulic_vsc.master import CoSimulation, CosimError
    res = CoSimulation({"w": wide3}, signals={"w.n": {"type": "constant", "value": U64[1]}},
                       parameters={"w.i": I64[0]}).run(0.1, 0.3)
    assert list(res["w.n_out"][1:]) == [U64[1]] * 3 and list(res["w.i_out"][1:]) == [I64[0]] * 3
    assert res["w.n_out"].dtype == np.uint64 and res["w.i_out"].dtype == np.int64
    for column, value, kind in (("i", I64[1] + 1, "Int64"), ("n", U64[1] + 1, "UInt64"), ("n", -1, "UInt64")):
        (tmp_path / "t.csv").write_text(f"time,{column}\n0,0\n1,{value}\n")
        done = cli_run(tmp_path, wide3, "--input", "t.csv")
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert f"t.csv, column {column}: {column} is {kind} (" in done.stderr and str(value) in done.stderr
    with pytest.raises(CosimError, match=r"w.i is Int64 \(-9223372036854775808 to 9223372036854775807\)"):
        CoSimulation({"w": wide3}, parameters={"w.i": I64[1] + 1})
    (tmp_path / "d.csv").write_text("time,i\n0,9.3e18\n")
    with pytest.raises(CosimError, match="column i: 9.3e18 is a whole number beyond 2\\*\\*53 written as a decimal"):
        CoSimulation({"w": wide3}, inputs={"w": "d.csv"}, folder=tmp_path)


def test_arrays_set_by_element_and_connected_element_by_element(wide3):
    """gain[2] set alone (gain[1] keeps its start, 1); a.z -> b.u whole (same shape: element by element);
    a.y[3] -> b.u[1] by element; y (3) to u (2) refused; a whole array given too many values refused."""
    from hydraulic_vsc.master import CoSimulation, CosimError
    ramp = {"type": "ramp", "start_time": 0, "duration": 1, "final": 1}
    res = CoSimulation({"a": wide3, "b": wide3}, [("a.z", "b.u")], signals={"a.u[1]": ramp, "a.u[2]": ramp},
                       parameters={"b.gain[2]": 5}).run(0.1, 0.5)
    for k in (1, 2):
        assert np.array_equal(res[f"b.u[{k}]"], res[f"a.z[{k}]"])
    assert np.array_equal(res["b.y[1]"], res["b.u[1]"]) and np.array_equal(res["b.y[2]"], 5 * res["b.u[2]"])
    assert np.ptp(res["b.y[2]"]) > 0
    res = CoSimulation({"a": wide3, "b": wide3}, [("a.y[3]", "b.u[1]")], signals={"a.u[1]": ramp}).run(0.1, 0.5)
    assert np.array_equal(res["b.u[1]"], res["a.y[3]"]) and np.array_equal(res["a.y[3]"], res["a.u[1]"])
    with pytest.raises(CosimError, match=r"cannot connect a.y to b.u: arrays connect to arrays of the same shape "
                                         r"\(here a.y 3 and b.u 2\)"):
        CoSimulation({"a": wide3, "b": wide3}, [("a.y", "b.u")])
    with pytest.raises(CosimError, match=r"Wide3.gain is an array of 2 Real: give 2 values"):
        api.run(api.fmu_scenario(wide3), set={"Wide3.gain": "1 2 3"})


def test_a_string_column_is_refused_by_name(tmp_path):
    """Typed3's label is a String parameter: its column gets one line naming it (Binary the same)."""
    typed3 = pythonfmu3_build("Typed3", tmp_path)
    (tmp_path / "s.csv").write_text("time,r,label\n0,1,hello\n")
    done = cli_run(tmp_path, typed3, "--input", "s.csv")
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert ("inputs of Typed3: s.csv, column label: label is a String; String and Binary variables take no table"
            in done.stderr)
