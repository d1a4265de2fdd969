"""The exclusive bounds of the project's parameters (beta > 0, m_a > 0, K_sigma > 0 ...): declared in the model
description (the tool's annotation, FMI 2.0 and 3.0 alike), each one a value the FMU itself refuses, and checked by
the master before any run: `--set`, a sweep's grid and its distributions get exit 2 and one line. Another tool's
FMU, without the annotation, is checked as before."""
import json
import subprocess
import sys

import pytest

from hydraulic_vsc.controller import ControllerParameters
from hydraulic_vsc.hvsc_spec.bounds import strict_bounds
from hydraulic_vsc.master import FMU, CoSimulation, CosimError, RunFailed
from hydraulic_vsc.plant import PlantParameters


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_the_tables_strict_bounds_are_declared(editions):
    plant, controller = strict_bounds(PlantParameters()), strict_bounds(ControllerParameters())
    assert {"beta", "m_a", "A_i", "tau"} <= set(plant) and {"K_sigma", "beta", "V_i"} <= set(controller)
    assert FMU(editions["HydraulicActuator"], "p").strict == plant
    assert FMU(editions["VSCForceController"], "c").strict == controller
    if "HydraulicActuator3" in editions:   # FMI 3.0: the same bounds, in <Annotations>
        assert FMU(editions["HydraulicActuator3"], "p").strict == plant


def test_every_declared_strict_bound_is_refused_by_the_fmu_itself(editions):
    """The declaration says what the FMU does: with the master's check taken away, the FMU fails its
    initialization at each bound, naming it."""
    tried = 0
    for model, path in editions.items():
        for name, lower in FMU(path, "m").strict.items():
            system = CoSimulation({"m": path})
            system.fmus["m"].strict = {}
            system.parameters = system.checked({f"m.{name}": lower})
            with pytest.raises(RunFailed, match=f"{name} must be > "):
                system.run(0.003, 0.003)
            tried += 1
    assert tried >= 25


def test_the_master_refuses_a_strict_bound_before_any_run(fmu_dir):
    plant = fmu_dir / "HydraulicActuator.fmu"
    for value in (0.0, -1.0):
        with pytest.raises(CosimError, match=r"m\.m_a must be > 0 \(got"):
            CoSimulation({"m": plant}, parameters={"m.m_a": value})
    CoSimulation({"m": plant}, parameters={"m.m_a": 1e-3})   # just above: accepted


def test_another_tools_fmu_keeps_its_checks(c_plant):
    fmu = FMU(c_plant, "p")
    assert fmu.strict == {}
    assert fmu.variables["valve_lag"].min == "0"   # an inclusive min of its own, still checked
    CoSimulation({"p": c_plant}, parameters={"p.valve_lag": 0.0})
    with pytest.raises(CosimError, match="must be >= 0"):
        CoSimulation({"p": c_plant}, parameters={"p.valve_lag": -1.0})


@pytest.mark.parametrize("setting", ["plant.beta=-1", "plant.m_a=0", "controller.K_sigma=-5"])
def test_run_set_gets_exit_2_and_one_line(tmp_path, fmu_dir, setting):
    done = cli("run", "--build-dir", str(fmu_dir), "--set", setting, "--out", "r.csv", cwd=tmp_path)
    name = setting.split("=")[0]
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        f"hydraulic-vsc: error: {name} must be > 0 (got '{setting.split('=')[1]}')"], done.stderr
    assert not (tmp_path / "r.csv").exists() and not any(tmp_path.iterdir())


def _sweep(tmp_path, fmu_dir, *args):
    done = cli("sweep", *args, "--build-dir", str(fmu_dir), "--out-dir", "sw", "--workers", "1", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "sw").exists()   # refused before it starts: no folder, no run
    return done.stderr


def test_sweep_refuses_its_grid(tmp_path, fmu_dir):
    err = _sweep(tmp_path, fmu_dir, "--vary", "controller.K_sigma=2000,-1")
    assert "controller.K_sigma must be > 0 (got '-1')" in err


@pytest.mark.parametrize("spec,message", [
    ({"type": "uniform", "low": -5, "high": 20}, "its low is out of range: plant.m_a must be > 0 (got -5)"),
    ({"type": "uniform", "low": 0, "high": 20}, "its low is out of range: plant.m_a must be > 0 (got 0)"),
    # the normal's draws decide: with seed 0, the 10th of 20 draws from N(12, 10) is negative
    ({"type": "normal", "mean": 12, "std": 10}, "draw 10 of 20 is out of range: plant.m_a must be > 0"),
])
def test_sweep_refuses_its_distribution(tmp_path, fmu_dir, spec, message):
    (tmp_path / "mc.json").write_text(json.dumps({"base": "baseline", "stop_time": 0.1,
                                                  "distributions": {"plant.m_a": spec}}))
    err = _sweep(tmp_path, fmu_dir, "mc.json", "--sample", "20", "--seed", "0")
    assert f"distribution of plant.m_a: {message}" in err


def test_a_normal_whose_draws_stay_in_range_runs(tmp_path, fmu_dir):
    (tmp_path / "mc.json").write_text(json.dumps({"base": "baseline", "stop_time": 0.3, "distributions": {
        "plant.m_a": {"type": "normal", "mean": 12, "std": 1}}, "signals": {
        "controller.F_d": {"type": "step", "time": 0.03, "initial": 0, "final": 1000}}}))
    done = cli("sweep", "mc.json", "--sample", "2", "--build-dir", str(fmu_dir), "--out-dir", "sw",
               "--workers", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "sw" / "table.csv").read_text().count("\n") == 3   # header and two runs
