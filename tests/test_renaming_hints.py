"""validate on another tool's plant says, at once, the --map and --scale that make it fit a slot, and a run whose
units differ names every such connection in one error with its --scale: the README's C plant (other names, kN
and bar) runs on the first try with what validate printed."""
import json
import shlex
import subprocess
import sys

import numpy as np

from hydraulic_vsc import api, validate

MAPS = ["--map", "plant.u=valve_cmd", "--map", "plant.F=force", "--map", "plant.v=velocity", "--map",
        "plant.p_i=pressure_in", "--map", "plant.p_o=pressure_out"]
SCALES = ["--scale", "controller.F=1000", "--scale", "controller.p_i=100000", "--scale", "controller.p_o=100000"]


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_validate_gives_the_command_that_runs_the_c_plant(c_plant, tmp_path, fmu_dir):
    done = cli("validate", str(c_plant), cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    hint = [line for line in done.stdout.splitlines() if "fits the plant slot renamed and scaled" in line]
    assert len(hint) == 1, done.stdout
    command = shlex.split(hint[0].split(": ", 1)[1])
    assert command[:4] == ["hydraulic-vsc", "run", "--plant", str(c_plant)]
    assert command[4:] == MAPS + SCALES   # every map and scale at once, none guessed wrong
    ran = cli(*command[1:], "--build-dir", str(fmu_dir), "--stop-time", "5.6", "--out", "r.csv", cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    # the same run as a scenario that connects the C plant by hand, as the README's example does
    sc = {"base": "baseline", "fmus": {"controller": "VSCForceController", "plant": str(c_plant)},
          "names": {"plant": {"u": "valve_cmd", "F": "force", "v": "velocity", "p_i": "pressure_in",
                              "p_o": "pressure_out"}},
          "connections": [{"from": "plant.F", "to": "controller.F", "factor": 1000}, ["plant.v", "controller.v"],
                          {"from": "plant.p_i", "to": "controller.p_i", "factor": 1e5},
                          {"from": "plant.p_o", "to": "controller.p_o", "factor": 1e5}, ["controller.u", "plant.u"]]}
    (tmp_path / "c.json").write_text(json.dumps(sc))
    by_hand = api.run(str(tmp_path / "c.json"), stop_time=5.6, build_dir=fmu_dir)
    data = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True, deletechars="")
    assert np.ptp(by_hand["controller.F"]) > 20   # the step moved the force
    for name in ("controller.F", "controller.p_i", "plant.F", "controller.u"):
        assert np.array_equal(data[name], by_hand[name]), name


def test_a_run_names_every_unit_mismatch_at_once(c_plant, tmp_path, fmu_dir):
    done = cli("run", "--plant", str(c_plant), *MAPS, "--build-dir", str(fmu_dir), "--out", "r.csv", cwd=tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    err = done.stderr
    for text in ("the units differ on 3 connection(s)", "plant.F [kN] -> controller.F [N]",
                 "plant.p_i [bar] -> controller.p_i [Pa]", "plant.p_o [bar] -> controller.p_o [Pa]",
                 " ".join(SCALES)):
        assert text in err, err
    assert not (tmp_path / "r.csv").exists()


def test_a_plant_of_our_names_in_other_units_gets_its_scales(c_plant):
    names = {"u": "valve_cmd", "F": "force", "v": "velocity", "p_i": "pressure_in", "p_o": "pressure_out"}
    check = validate.interface_check(c_plant, "plant", names)
    assert not check.problems and "scale: " + " ".join(SCALES) in check.notes
    unnamed = validate.interface_check(c_plant, "plant")   # as a scenario's plant, without the name map
    assert "renamed and scaled: hydraulic-vsc run --plant" in unnamed.problems[0]
    assert " ".join(MAPS + SCALES) in unnamed.problems[0]
