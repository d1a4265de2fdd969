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


def pythonfmu3_build(name, out):
    pytest.importorskip("pythonfmu3")
    shutil.copy(HERE / "fmus" / f"{name}.py", out)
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
    rows, _ = sweep.run(sc, vary={"Stop.stop_at": [0.45, 2.0]}, out_dir=tmp_path / "s", workers=1)
    assert [r["status"] for r in rows] == ["ok (stopped by Stop at t = 0.45 s)", "ok"]
    assert api.read_csv(tmp_path / "s" / rows[0]["file"]).time[-1] == pytest.approx(0.45)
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
