"""C hosts: a C program loads the project's FMUs with dlopen, from a clean environment, without LD_PRELOAD.

The FMUs' linux64 binary is the shim (fmu_src/shim/hvsc_shim.c) in front of pythonfmu's wrapper; the C host
compiled here instantiates, steps and reads outputs, and must get the Python modules' own numbers.
"""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from hydraulic_vsc.controller import ControllerParameters, control
from hydraulic_vsc.plant import HydraulicActuator, PlantParameters

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
CLEAN = {"PATH": "/usr/bin:/bin"}   # no PYTHONPATH, VIRTUAL_ENV, PYTHONHOME or LD_PRELOAD


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    out = tmp_path_factory.mktemp("host") / "host"
    subprocess.run(["gcc", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(Path(__file__).parent / "fmus_c" / "host.c"), "-o", str(out), "-ldl"], check=True)
    return out


def run_host(host, fmu, tmp_path, steps, inputs, outputs, identifier=None, env=CLEAN):
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = tmp_path / fmu.stem
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    done = subprocess.run([str(host), str(folder), identifier or md.coSimulation.modelIdentifier, md.guid,
                           str(steps), "0.003", ",".join(f"{vr[k]}={v!r}" for k, v in inputs.items()),
                           ",".join(str(vr[k]) for k in outputs)], capture_output=True, text=True, env=env,
                          timeout=120)
    return done


def test_the_plant_steps_in_a_c_host(host, fmu_dir, tmp_path):
    done = run_host(host, fmu_dir / "HydraulicActuator.fmu", tmp_path, 50, {"u": 1.0}, ["F", "x", "v"])
    assert done.returncode == 0, done.stderr
    theirs = np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])
    model = HydraulicActuator(PlantParameters())
    model.set_command(1.0)
    ours = []
    for _ in range(50):
        model.advance(0.003)
        ours.append([model.outputs[k] for k in ("F", "x", "v")])
    assert theirs.shape == (50, 3) and np.ptp(theirs[:, 0]) > 100
    assert np.array_equal(theirs, np.array(ours))


def test_the_controller_computes_in_a_c_host(host, fmu_dir, tmp_path):
    inputs = {"F": 400.0, "F_d": 1000.0, "v": 0.01, "p_i": 1.0e7, "p_o": 8.0e6}
    done = run_host(host, fmu_dir / "VSCForceController.fmu", tmp_path, 1, inputs, ["u", "u_c", "u_n"])
    assert done.returncode == 0, done.stderr
    expected = control(ControllerParameters(), *inputs.values())
    assert [float(x) for x in done.stdout.split(",")] == [expected.u, expected.u_c, expected.u_n]


def test_without_the_shim_a_c_host_cannot_load_pythonfmus_binary(host, fmu_dir, tmp_path):
    """The control experiment: pythonfmu's own binary is not linked to libpython."""
    done = run_host(host, fmu_dir / "HydraulicActuator.fmu", tmp_path, 1, {"u": 0.0}, ["F"],
                    identifier="HydraulicActuator_pythonfmu")
    assert done.returncode == 3 and "undefined symbol" in done.stderr


def test_a_wrong_libpython_is_reported(host, fmu_dir, tmp_path):
    done = run_host(host, fmu_dir / "HydraulicActuator.fmu", tmp_path, 1, {"u": 0.0}, ["F"],
                    env={**CLEAN, "HVSC_LIBPYTHON": "/nonexistent/libpython.so"})
    assert done.returncode == 4 and "cannot load libpython '/nonexistent/libpython.so'" in done.stderr


def test_the_signal_source_runs_in_a_c_host(host, fmu_dir, tmp_path):
    """SignalSource's defaults: a constant 0; the host sets no input (it has none) and reads y."""
    done = run_host(host, fmu_dir / "SignalSource.fmu", tmp_path, 3, {}, ["y"])
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0", "0", "0"]


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_the_teardown_touches_no_freed_memory(host, fmu_dir, tmp_path):
    """pythonfmu's finalizePythonInterpreter used to decrement a count in memory its own static destructor
    had freed (valgrind: 'Invalid read ... in finalizePythonInterpreter'); the shim now calls it first.
    Without the shim's exit handler this test finds that read."""
    md = read_model_description(str(fmu_dir / "SignalSource.fmu"))
    folder = tmp_path / "s"
    with zipfile.ZipFile(fmu_dir / "SignalSource.fmu") as z:
        z.extractall(folder)
    done = subprocess.run(["valgrind", str(host), str(folder), "SignalSource", md.guid, "3", "0.003", "", "11"],
                          capture_output=True, text=True, env=CLEAN, timeout=300)
    assert done.returncode == 0 and "ERROR SUMMARY" in done.stderr, done.stderr[-2000:]
    assert "finalizePythonInterpreter" not in done.stderr, done.stderr[-3000:]
