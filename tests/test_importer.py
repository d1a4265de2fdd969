"""The master as an importer of other tools' FMUs: every variable type, input tables as the FMI cross-check
writes them, the DefaultExperiment tolerance; each single FMU against fmpy.simulate_fmu on the same step,
inputs and tolerance. The FMUs are C, compiled here (tests/fmus_c)."""
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from hydraulic_vsc import api, store, yardstick
from hydraulic_vsc.master import CoSimulation, CosimError

HERE = Path(__file__).parent
# a jump at 0.3 (two rows at that time), an Integer parameter changed by the table at 0.3 and 0.6
TABLE = "time,r,n,flag,mode,inc\n0,0,1,0,1,1\n0.3,3,1,0,2,1\n0.3,1,2,1,2,2\n0.6,1,0,1,3,-1\n1,2,0,0,3,-1\n"
OUTPUTS = ["r_sum", "count", "level", "on", "tolerance"]


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("typed")
    return {name: yardstick.build(name, out, HERE / "fmus_c") for name in ("Typed", "Feedthrough")}


def fmpy_run(fmu, table_path, stop, h, outputs, start_values=None):
    signals = np.genfromtxt(table_path, delimiter=",", names=True)
    return simulate_fmu(str(fmu), start_time=0.0, stop_time=stop, output_interval=h, input=signals,
                        output=outputs, start_values=start_values or {})


def assert_close(ours, theirs, name):
    scale = max(np.ptp(theirs), abs(theirs).max(), 1e-300)
    assert np.abs(ours - theirs).max() <= 1e-12 * scale, (name, ours, theirs)


def test_every_type_against_fmpy(c_fmus, tmp_path):
    table = tmp_path / "Typed_in.csv"
    table.write_text(TABLE)
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--fmu", str(c_fmus["Typed"]),
                           "--input", str(table), "--set", "Typed.label=hello", "--set", "Typed.scale=2",
                           "--out", str(tmp_path / "typed.csv")], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "outputs not recorded (not numbers): Typed.name" in done.stdout and "no metrics" not in done.stderr
    ours = api.read_csv(tmp_path / "typed.csv")
    theirs = fmpy_run(c_fmus["Typed"], table, 1.0, 0.1, OUTPUTS, {"scale": 2.0})
    assert len(theirs) == len(ours.time) == 11
    assert np.allclose(theirs["time"], ours.time, rtol=0, atol=1e-12)
    for name in OUTPUTS:
        assert_close(ours[f"Typed.{name}"], theirs[name].astype(float), name)
    # worked by hand: count adds inc * n each step; the jump at 0.3 takes the later row (n = 2, inc = 2)
    assert list(ours["Typed.count"][:8]) == [0, 1, 2, 3, 7, 11, 15, 15]
    assert set(ours["Typed.on"]) == {0.0, 1.0} and ours["Typed.level"][-1] == 3


def test_connections_signals_and_parameters_of_every_type(c_fmus, tmp_path):
    (tmp_path / "n.csv").write_text("time,value\n0,1\n0.5,1\n0.5,3\n")
    sim = CoSimulation({"a": c_fmus["Typed"], "b": c_fmus["Typed"]},
                       [("a.count", "b.n"), ("a.on", "b.flag"), ("a.level", "b.mode"), ("a.r_sum", "b.r")],
                       signals={"a.n": {"type": "table", "file": "n.csv"},
                                "a.flag": {"type": "step", "time": 0.2, "initial": 0, "final": 1},
                                "a.mode": {"type": "constant", "value": 3}, "a.r": {"type": "constant", "value": 1}},
                       parameters={"a.label": "left", "b.inc": 2, "a.inc": "-1"}, folder=tmp_path)
    res = sim.run(0.1, 1.0)
    assert np.array_equal(res["b.n"], res["a.count"]) and np.array_equal(res["b.flag"], res["a.on"])
    count = np.concatenate([[0], np.cumsum(-np.where(res.time < 0.5 - 1e-9, 1, 3))[:-1]])
    assert np.array_equal(res["a.count"], count)
    assert np.array_equal(res["b.count"], np.concatenate([[0], np.cumsum(2 * count)[:-1]]))


@pytest.mark.parametrize("kw,message", [
    (dict(signals={"a.n": {"type": "step", "time": 0.2, "initial": 0, "final": 1.5}}),
     "signal a.n: a.n is Integer: its signal's values must be whole numbers"),
    (dict(signals={"a.flag": {"type": "constant", "value": 2}}), "a.flag is Boolean: its signal's values must be 0 or 1"),
    (dict(signals={"a.n": {"type": "ramp", "start_time": 0, "duration": 1, "final": 3}}), "not a ramp"),
    (dict(signals={"a.mode": {"type": "step", "time": 0.5, "initial": 1, "final": 4}}),
     "a.mode is an Enumeration of off \\(1\\), low \\(2\\), high \\(3\\): its signal's values must be among them"),
    (dict(connections=[("a.count", "b.r")]), r"cannot connect a.count \(Integer\) to b.r \(Real\)"),
    (dict(connections=[("a.name", "b.label")]), "b.label is parameter, expected input"),
    (dict(parameters={"a.label": 3}), "label is String: give a string"),
    (dict(parameters={"a.mode": "medium"}), "mode is an Enumeration of off \\(1\\), low \\(2\\), high \\(3\\)"),
    (dict(feedthrough={"a": "some"}), "feedthrough of a: give none"),
])
def test_bad_typed_input_is_one_line(c_fmus, kw, message):
    with pytest.raises(CosimError, match=message):
        CoSimulation({"a": c_fmus["Typed"], "b": c_fmus["Typed"]}, **kw)


def test_enumeration_by_name_and_a_table_naming_an_output(c_fmus, tmp_path):
    sim = CoSimulation({"a": c_fmus["Typed"]}, parameters={"a.mode": "high"})
    assert sim.parameters == {"a.mode": 3}
    (tmp_path / "bad.csv").write_text("time,count\n0,1\n")
    with pytest.raises(CosimError, match="column count: a has no input or tunable parameter"):
        CoSimulation({"a": c_fmus["Typed"]}, inputs={"a": "bad.csv"}, folder=tmp_path)
    (tmp_path / "back.csv").write_text("time,r\n0,1\n0.5,1\n0.4,2\n")
    with pytest.raises(CosimError, match="times that do not decrease"):
        CoSimulation({"a": c_fmus["Typed"]}, inputs={"a": "back.csv"}, folder=tmp_path)


def test_feedthrough_fmu_against_fmpy(c_fmus, tmp_path):
    """y = a u + b: fmpy records each step's outputs before the next inputs are set, so its y at t_k is
    a u(t_(k-1)) + b where ours (the exchanged value) is a u(t_k) + b."""
    table = tmp_path / "Feedthrough_in.csv"
    table.write_text("time,u\n0,0\n0.4,2\n0.4,-1\n1,3\n")
    sc = api.fmu_scenario(c_fmus["Feedthrough"], table)
    ours = api.run(sc, set={"Feedthrough.a": 2.0, "Feedthrough.b": 0.5})
    theirs = fmpy_run(c_fmus["Feedthrough"], table, 1.0, 0.1, ["y"], {"a": 2.0, "b": 0.5})
    assert ours.loops == [] and len(ours.time) == len(theirs) == 11
    assert_close(ours["Feedthrough.y"][:-1], theirs["y"][1:], "y")
    u = np.interp(ours.time, [0, 0.4, 1], [0, 2, 3])
    u[ours.time >= 0.4 - 1e-12] = np.interp(ours.time[ours.time >= 0.4 - 1e-12], [0.4, 1], [-1, 3])
    assert np.abs(ours["Feedthrough.y"] - (2.0 * u + 0.5)).max() < 1e-12


def test_the_tolerance_reaches_setup_experiment_as_fmpy_gives_it(c_fmus, tmp_path):
    """Typed's DefaultExperiment says 1e-5 and its output `tolerance` is what setupExperiment received."""
    table = tmp_path / "Typed_in.csv"
    table.write_text(TABLE)
    sc = api.fmu_scenario(c_fmus["Typed"], table)
    assert api.run(sc)["Typed.tolerance"][-1] == 1e-5
    assert fmpy_run(c_fmus["Typed"], table, 1.0, 0.1, ["tolerance"])["tolerance"][-1] == 1e-5
    assert api.run(sc, tolerance=1e-3)["Typed.tolerance"][-1] == 1e-3
    sc.tolerance = 1e-7   # the scenario key
    assert api.run(sc)["Typed.tolerance"][-1] == 1e-7
    with pytest.raises(CosimError, match="tolerance must be a positive number"):
        CoSimulation({"a": c_fmus["Typed"]}).run(0.1, 1.0, tolerance=-1.0)


def test_our_fmus_ignore_the_setup_experiment_tolerance(fmu_dir):
    """The plant's integrator takes its own `tolerance` parameter: a tolerance given to setupExperiment
    leaves the shipped scenarios' numbers as they were."""
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.05, "initial": 0.0, "final": 1000.0}}
    plain = api.run(sc, build_dir=fmu_dir, stop_time=0.3)
    loose = api.run(sc, build_dir=fmu_dir, stop_time=0.3, tolerance=1e-2)
    assert np.ptp(plain["plant.F"]) > 5
    assert all(np.array_equal(plain[c], loose[c]) for c in plain.columns)


def test_info_and_validate_show_every_type(c_fmus, tmp_path):
    run = [sys.executable, "-m", "hydraulic_vsc.cli"]
    info = subprocess.run(run + ["info", str(c_fmus["Typed"])], capture_output=True, text=True)
    assert info.returncode == 0 and "{off=1, low=2, high=3}" in info.stdout
    assert all(f"  {name} " in info.stdout for name in ("n", "mode", "flag", "label", "name", "count", "on"))
    check = subprocess.run(run + ["validate", str(c_fmus["Typed"])], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout
    assert "variables by type: 2 Boolean, 2 Enumeration, 3 Integer, 4 Real, 2 String" in check.stdout


def test_a_scenario_takes_an_input_table(c_fmus, tmp_path):
    (tmp_path / "in.csv").write_text(TABLE)
    shutil.copy(c_fmus["Typed"], tmp_path / "Typed.fmu")
    (tmp_path / "s.json").write_text('{"fmus": {"t": "Typed.fmu"}, "inputs": {"t": "in.csv"}, "step": 0.1, '
                                     '"stop_time": 1}')
    res = api.run(tmp_path / "s.json")
    assert list(res["t.count"][:8]) == [0, 1, 2, 3, 7, 11, 15, 15]
    with pytest.raises(CosimError, match="input tables cannot be exported"):
        api.export_ssp(tmp_path / "s.json", tmp_path / "s.ssp")


@pytest.fixture(scope="module")
def typed3(tmp_path_factory):
    """Typed3.fmu, a pythonfmu3 FMU (tests/fmus/Typed3.py)."""
    pytest.importorskip("pythonfmu3")
    out = tmp_path_factory.mktemp("typed3")
    shutil.copy(HERE / "fmus" / "Typed3.py", out)
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(out / "Typed3.py"), "-d",
                    str(out)], check=True, capture_output=True, cwd=out)
    return out / "Typed3.fmu"


def test_fmi3_types_against_fmpy(typed3, tmp_path):
    """FMI 3.0's Int32, Int64, UInt64, Boolean and Float64 (a pythonfmu3 FMU, tests/fmus/Typed3.py)."""
    shutil.copy(typed3, tmp_path)
    table = tmp_path / "Typed3_in.csv"
    table.write_text("time,r,n,flag,inc\n0,0,1,0,1\n0.3,3,1,0,1\n0.3,1,2,1,2\n0.6,1,0,1,3\n1,2,0,0,3\n")
    ours = api.run(api.fmu_scenario(tmp_path / "Typed3.fmu", table), step=0.1, stop_time=1.0,
                   set={"Typed3.label": "three"})
    theirs = fmpy_run(tmp_path / "Typed3.fmu", table, 1.0, 0.1, ["r_sum", "count", "on", "pair"])
    for name in ("r_sum", "count", "on"):
        assert_close(ours[f"Typed3.{name}"], theirs[name].astype(float), name)
    for k in (1, 2):   # an array: one column per element
        assert_close(ours[f"Typed3.pair[{k}]"], theirs["pair"][:, k - 1], f"pair[{k}]")
    assert list(ours["Typed3.count"][:8]) == [0, 1, 2, 3, 7, 11, 15, 15]
    assert ours.unrecorded == []
    with pytest.raises(CosimError, match="cannot connect a.pair to b.r: arrays connect to arrays of the same shape"):
        CoSimulation({"a": tmp_path / "Typed3.fmu", "b": tmp_path / "Typed3.fmu"}, [("a.pair", "b.r")])


def test_64_bit_values_beyond_2_53_are_recorded_exactly(typed3):
    """Int64 count = k (2**53 + 1), beyond what float64 holds: the results keep every bit (np.int64)."""
    step = {"a.n": {"type": "constant", "value": 1}}
    res = CoSimulation({"a": typed3}, signals=step, parameters={"a.inc": 2**53 + 1}).run(0.1, 0.3)
    assert res["a.count"].dtype == np.int64 and list(res["a.count"]) == [0, 2**53 + 1, 2 * (2**53 + 1), 3 * (2**53 + 1)]


def test_the_result_file_has_every_digit_of_a_64_bit_column(typed3, tmp_path):
    shutil.copy(typed3, tmp_path)
    (tmp_path / "in.csv").write_text("time,n\n0,1\n1,1\n")
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--fmu", "Typed3.fmu", "--input", "in.csv",
                           "--set", f"Typed3.inc={2**53 + 1}", "--step", "0.1", "--stop-time", "0.3"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = (tmp_path / "results.csv").read_text().splitlines()
    count = rows[0].split(",").index("Typed3.count")
    assert [row.split(",")[count] for row in rows[1:]] == [str(k * (2**53 + 1)) for k in range(4)]


@pytest.mark.parametrize("isolate", [False, True])
def test_a_string_parameter_reaches_the_fmu(c_fmus, isolate):
    from hydraulic_vsc.master.isolated import IsolatedFMU
    from hydraulic_vsc.master import FMU
    fmu = (IsolatedFMU if isolate else FMU)(c_fmus["Typed"], "t")
    fmu.instantiate(0.0, 1.0)
    try:
        fmu.set(["label", "mode"], ["hello", 3], time=0.0)
        fmu.enter_initialization()
        fmu.call("exitInitializationMode")
        assert fmu.call("getString", [1]) == [b"hello!"] and fmu.reader(["mode"])() == [3]
    finally:
        fmu.free()


def test_an_ssp_archive_carries_typed_connections_and_a_string(c_fmus, tmp_path):
    shutil.copy(c_fmus["Typed"], tmp_path / "Typed.fmu")
    (tmp_path / "s.json").write_text('{"fmus": {"a": "Typed.fmu", "b": "Typed.fmu"}, "connections": [["a.count", "b.n"], '
                                     '["a.level", "b.mode"], ["a.on", "b.flag"]], "parameters": {"a.label": "hello", '
                                     '"b.inc": 3, "a.mode": "high"}, "step": 0.1, "stop_time": 1}')
    back = api.load_scenario(api.export_ssp(tmp_path / "s.json", tmp_path / "s.ssp"))
    assert back.parameters == {"a.label": "hello", "b.inc": "3", "a.mode": "3"}   # typed when the system is made
    assert sorted(map(tuple, back.connections)) == [("a.count", "b.n"), ("a.level", "b.mode"), ("a.on", "b.flag")]
    mine, theirs = api.run(tmp_path / "s.json"), api.run(back)
    assert all(np.array_equal(mine[c], theirs[c]) for c in mine.columns)


def with_experiment(fmu, out, experiment):
    """A copy of the FMU with another DefaultExperiment element."""
    import re
    import zipfile
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(r"<DefaultExperiment[^>]*/>", experiment, data.decode()).encode()
            dst.writestr(item, data)
    return out


@pytest.mark.parametrize("experiment,step,rows", [
    ('<DefaultExperiment startTime="0" stopTime="2" stepSize="5e-4"/>', 2e-3, 1001),   # doubled twice
    ('<DefaultExperiment startTime="0" stopTime="3"/>', 5e-3, 601),                   # fmpy's auto_interval
    ('<DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>', 0.1, 11),
])
def test_run_fmu_takes_fmpys_default_step(c_fmus, tmp_path, experiment, step, rows):
    """Without a step, `run --fmu` samples where fmpy.simulate_fmu without an output_interval does: same
    times, same outputs (a table without jumps, which fmpy would step to)."""
    fmu = with_experiment(c_fmus["Typed"], tmp_path / "Typed.fmu", experiment)
    table = tmp_path / "Typed_in.csv"
    table.write_text("time,r,n\n0,0,1\n3,2,1\n")
    ours = api.run(api.fmu_scenario(fmu, table))
    theirs = simulate_fmu(str(fmu), input=np.genfromtxt(table, delimiter=",", names=True), output=OUTPUTS)
    assert api.fmu_scenario(fmu).step == step and len(ours.time) == len(theirs) == rows
    assert np.allclose(ours.time, theirs["time"], rtol=0, atol=1e-12)
    for name in OUTPUTS:
        assert_close(ours[f"Typed.{name}"], theirs[name].astype(float), name)
    assert ours["Typed.count"][-1] == rows - 1   # count += n = 1 at every step


def test_a_sweep_runs_each_point_as_api_run_does(c_fmus, tmp_path):
    """A sweep's worker keeps its system between runs; each run still gets the scenario's input table, the
    tolerance given to the sweep (Typed outputs what setupExperiment received) and its point's parameter."""
    from hydraulic_vsc import sweep
    table = tmp_path / "Typed_in.csv"
    table.write_text(TABLE)
    sc = api.fmu_scenario(c_fmus["Typed"], table)
    rows, _ = sweep.run(sc, vary={"Typed.scale": ["2", "3"]}, out_dir=tmp_path / "s", workers=1, tolerance=1e-3,
                        keep=store.Keep(store.ALL))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    for row, scale in zip(rows, (2.0, 3.0)):
        swept = store.read_results(tmp_path / "s" / row["file"])
        direct = api.run(sc, set={"Typed.scale": scale}, tolerance=1e-3)
        assert swept["Typed.tolerance"][-1] == 1e-3 and np.ptp(direct["Typed.r_sum"]) > 0
        for name in direct.names():
            assert np.array_equal(swept[name], direct[name]), name
