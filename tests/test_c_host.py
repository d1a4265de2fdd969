"""C hosts: a C program loads the project's FMUs with dlopen, from a clean environment, without LD_PRELOAD, in
both editions, FMI 2.0 and FMI 3.0.

The FMUs' Linux binary is the shim (fmu_src/shim/hvsc_shim.c) in front of pythonfmu's (pythonfmu3's) wrapper;
the C host compiled here (tests/fmus_c/host.c, once per FMI version) instantiates, steps and reads outputs,
and must get the Python modules' own numbers.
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


EDITIONS = [2, 3]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """{FMI version: the C host's executable}."""
    out = tmp_path_factory.mktemp("host")
    for fmi in EDITIONS:
        subprocess.run(["gcc", "-O2", f"-DHOST_FMI={fmi}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                        str(Path(__file__).parent / "fmus_c" / "host.c"), "-o", str(out / f"host{fmi}"), "-ldl"],
                       check=True)
    return {fmi: out / f"host{fmi}" for fmi in EDITIONS}


@pytest.fixture(params=EDITIONS, ids=["fmi2", "fmi3"])
def edition(request, hosts, fmu_dir):
    """(the C host, a function of a model's name giving its FMU) for one FMI version."""
    if request.param == 2:
        return hosts[2], lambda model: fmu_dir / f"{model}.fmu"
    folder = request.getfixturevalue("fmu3_dir")
    return hosts[3], lambda model: folder / f"{model}3.fmu"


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


def test_the_plant_steps_in_a_c_host(edition, tmp_path):
    host, fmu = edition
    done = run_host(host, fmu("HydraulicActuator"), tmp_path, 50, {"u": 1.0}, ["F", "x", "v"])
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


def test_the_controller_computes_in_a_c_host(edition, tmp_path):
    host, fmu = edition
    inputs = {"F": 400.0, "F_d": 1000.0, "v": 0.01, "p_i": 1.0e7, "p_o": 8.0e6}
    done = run_host(host, fmu("VSCForceController"), tmp_path, 1, inputs, ["u", "u_c", "u_n"])
    assert done.returncode == 0, done.stderr
    expected = control(ControllerParameters(), *inputs.values())
    assert [float(x) for x in done.stdout.split(",")] == [expected.u, expected.u_c, expected.u_n]


def test_without_the_shim_a_c_host_cannot_load_pythonfmus_binary(edition, tmp_path):
    """The control experiment: pythonfmu's (pythonfmu3's) own binary is not linked to libpython."""
    host, fmu = edition
    path = fmu("HydraulicActuator")
    done = run_host(host, path, tmp_path, 1, {"u": 0.0}, ["F"], identifier=f"{path.stem}_pythonfmu")
    assert done.returncode == 3 and "undefined symbol" in done.stderr


def test_a_wrong_libpython_is_reported(edition, tmp_path):
    host, fmu = edition
    done = run_host(host, fmu("HydraulicActuator"), tmp_path, 1, {"u": 0.0}, ["F"],
                    env={**CLEAN, "HVSC_LIBPYTHON": "/nonexistent/libpython.so"})
    assert done.returncode == 4 and "cannot load libpython '/nonexistent/libpython.so'" in done.stderr


def test_the_signal_source_runs_in_a_c_host(edition, tmp_path):
    """SignalSource's defaults: a constant 0; the host sets no input (it has none) and reads y."""
    host, fmu = edition
    done = run_host(host, fmu("SignalSource"), tmp_path, 3, {}, ["y"])
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0", "0", "0"]


def test_the_sensor_measures_in_a_c_host(edition, tmp_path):
    """RigSensor's defaults: no noise, no quantisation; the measurements are the inputs."""
    host, fmu = edition
    inputs = {"F": 123.25, "x": 0.00125, "v": -0.0375}
    done = run_host(host, fmu("RigSensor"), tmp_path, 2, inputs, ["F_m", "x_m", "v_m"])
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split(",")] for line in done.stdout.split()] == [list(inputs.values())] * 2


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_the_teardown_touches_no_freed_memory(hosts, fmu_dir, tmp_path):
    """pythonfmu's finalizePythonInterpreter used to decrement a count in memory its own static destructor
    had freed (valgrind: 'Invalid read ... in finalizePythonInterpreter'); the shim now calls it first.
    Without the shim's exit handler this test finds that read. (FMI 2.0 only, 40 s under valgrind; the FMI 3.0
    edition, whose pythonfmu3 wrapper keeps its state the same way, passed it too when tried.)"""
    host, path = hosts[2], fmu_dir / "SignalSource.fmu"
    md = read_model_description(str(path))
    y = next(v.valueReference for v in md.modelVariables if v.name == "y")
    folder = tmp_path / "s"
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    done = subprocess.run(["valgrind", str(host), str(folder), path.stem, md.guid, "3", "0.003", "", str(y)],
                          capture_output=True, text=True, env=CLEAN, timeout=300)
    assert done.returncode == 0 and "ERROR SUMMARY" in done.stderr, done.stderr[-2000:]
    assert "finalizePythonInterpreter" not in done.stderr, done.stderr[-3000:]
