"""The project's FMUs in a plain Python host: a virtual environment with only fmpy and numpy (and what fmpy
needs), no hydraulic_vsc, no pythonfmu, none of the master's import hygiene, as a user's own script has it.

Each FMU carries its code as a package named after a digest of its sources (hydraulic_vsc/build.py), imported
from its own resources folder: FMUs of one build or of two, in any order, alone, together or beside another
pythonfmu FMU whose modules are named like ours, each run their own code. The host's scripts here also put
modules named `plant`, `controller`, `hvsc_spec` and `fmu_src` first on sys.path that fail when imported.
"""
import importlib.util
import json
import os
import subprocess
import sys
import textwrap
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api, build
from hydraulic_vsc.master import CoSimulation
from hydraulic_vsc.hvsc_spec import PSI
from hydraulic_vsc.plant import HydraulicActuator, PlantParameters

H, STEPS = 0.003, 10
# each FMU with inputs and parameters that move its outputs (constant inputs: fmpy's and the master's rows agree)
CASES = {"HydraulicActuator": {"u": 0.5, "p_i0": 1.2e7},
         "VSCForceController": {"F": 400.0, "F_d": 1000.0, "v": 0.01, "p_i": 1.0e7, "p_o": 8.0e6},
         "RigSensor": {"F": 123.456, "x": 0.00123, "v": 0.01, "q_F": 0.5, "q_x": 1e-4},
         "SignalSource": {"type": 3, "initial": 1.0, "final": 2.0, "start_time": 0.006, "duration": 0.015}}


@pytest.fixture(scope="session")
def plain_python(tmp_path_factory):
    """The interpreter of a fresh virtual environment with this fmpy and numpy only. pip installs them from a
    wheel folder kept in the user's cache (filled from the package index the first time), so the environment
    takes seconds; without the index and the folder, the tests that need it are skipped."""
    pins = [f"fmpy=={version('fmpy')}", f"numpy=={version('numpy')}"]
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hydraulic-vsc"
    wheels = cache / f"plain-host-wheels-py{sys.version_info[0]}{sys.version_info[1]}"
    venv = tmp_path_factory.mktemp("plain") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    install = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-index",
               "--find-links", str(wheels), *pins]
    if subprocess.run(install, capture_output=True).returncode != 0:
        fetched = subprocess.run([sys.executable, "-m", "pip", "download", "-q", "-d", str(wheels), *pins],
                                 capture_output=True, text=True)
        done = subprocess.run(install, capture_output=True, text=True) if fetched.returncode == 0 else fetched
        if done.returncode != 0:
            pytest.skip(f"pip cannot install {' '.join(pins)} into a fresh environment: "
                        f"{(done.stderr or done.stdout).strip().splitlines()[-1:]}")
    return python


def run_plain(python, script, *args, tmp_path):
    """Run `script` in the plain environment, from an empty folder, with host modules of our package names
    that fail if imported first on sys.path; returns what it prints, as JSON."""
    host = tmp_path / "host_modules"
    host.mkdir(exist_ok=True)
    for name in ("plant", "controller", "hvsc_spec", "fmu_src", "hvsc_model"):
        (host / f"{name}.py").write_text(f"raise ImportError('the host\\'s own {name}, not the FMU\\'s')\n")
    prelude = f"import sys\nsys.path.insert(0, {str(host)!r})\n"
    done = subprocess.run([str(python), "-c", prelude + textwrap.dedent(script), *map(str, args)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300,
                          env={"PATH": os.environ["PATH"], "HOME": str(tmp_path)})
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def other_pythonfmu(tmp_path_factory):
    """Another tool's pythonfmu FMU whose resources hold modules named `plant` and `controller`."""
    stage = tmp_path_factory.mktemp("other")
    (stage / "plant.py").write_text("GAIN = 3.0\n")
    (stage / "controller.py").write_text("OFFSET = 1.0\n")
    (stage / "Other.py").write_text(textwrap.dedent('''
        from pythonfmu import Fmi2Causality, Fmi2Slave, Real

        import controller
        import plant


        class Other(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.y = plant.GAIN + controller.OFFSET
                self.register_variable(Real("y", causality=Fmi2Causality.output))

            def do_step(self, t, h):
                return True
    '''))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / "Other.py"), "-d", str(stage),
                    str(stage / "plant.py"), str(stage / "controller.py")], check=True, capture_output=True, cwd=stage)
    return stage / "Other.fmu"


def outputs_of(path):
    from fmpy import read_model_description
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def master_run(path, values):
    """The master's run of one FMU with these inputs (constant signals) and parameters: {output: list}."""
    from fmpy import read_model_description
    inputs = {v.name for v in read_model_description(str(path)).modelVariables if v.causality == "input"}
    res = CoSimulation({"m": path}, signals={f"m.{k}": {"type": "constant", "value": v}
                                              for k, v in values.items() if k in inputs},
                       parameters={f"m.{k}": v for k, v in values.items() if k not in inputs}).run(H, STEPS * H)
    return {name: res[f"m.{name}"].tolist() for name in outputs_of(path)}


TURNS = '''
import json, sys
import fmpy
cases, other = json.loads(sys.argv[1]), sys.argv[2]
rounds = []
for _ in range(2):
    fmpy.simulate_fmu(other, stop_time=0.03, output_interval=0.003)
    got = {}
    for path, values, names in cases:
        r = fmpy.simulate_fmu(path, start_values=values, stop_time=%r, output_interval=%r, output=names)
        got[path] = {n: r[n].tolist() for n in names}
    rounds.append(got)
print(json.dumps(rounds))
''' % (STEPS * H, H)


def test_each_fmu_in_turn_twice_over_in_one_plain_process(plain_python, fmu_dir, other_pythonfmu, request,
                                                          tmp_path):
    """simulate_fmu of the four FMUs one after the other, and of their FMI 3.0 editions (with pythonfmu3), twice,
    after another pythonfmu FMU each time: fmpy removes each unzip folder after the run, which once left the
    next FMU without its modules."""
    paths = [(model, str(fmu_dir / f"{model}.fmu")) for model in build.FMUS]
    if importlib.util.find_spec("pythonfmu3") is not None:
        fmu3_dir = request.getfixturevalue("fmu3_dir")
        paths += [(model, str(fmu3_dir / f"{model}3.fmu")) for model in build.FMUS]
    cases = [(path, CASES[model], outputs_of(path)) for model, path in paths]
    rounds = run_plain(plain_python, TURNS, json.dumps(cases), other_pythonfmu, tmp_path=tmp_path)
    for model, path in paths:
        expected = master_run(path, CASES[model])
        assert any(np.any(np.array(v) != 0) for v in expected.values()), model   # not all idle at zero
        first, second = (got[path] for got in rounds)
        assert first == second, model   # to the bit: the second round runs the same code
        for name, values in expected.items():
            # simulate_fmu steps from t_n to start + (n + 1) h, a step a bit off h now and then, where the master
            # steps h: the plant's integrator sees that, about 1e-15 of the range (measured); the others not at all
            span = np.ptp(values) or abs(values[0])
            assert np.max(np.abs(np.array(first[name]) - values)) <= 1e-12 * span, (model, name)


LOOP = '''
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
plant_path, controller_path, steps, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
def load(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}
plant, p = load(plant_path, "plant")
controller, c = load(controller_path, "controller")
measured = ["F", "v", "p_i", "p_o"]
rows = []
for k in range(steps + 1):
    t = 0.0 + k * h
    # gauss-seidel in the order of the dependencies: the plant's outputs depend on no input, the controller's
    # on all of its inputs, so the plant is read, the controller set and read, the plant set
    values = plant.getReal([p[n] for n in measured])
    F_d = 1000.0 if t >= 5.0 else 0.0
    controller.setReal([c[n] for n in measured] + [c["F_d"]], values + [F_d])
    u, = controller.getReal([c["u"]])
    plant.setReal([p["u"]], [u])
    rows.append(values + [u])
    if k < steps:
        plant.doStep(t, h)
        controller.doStep(t, h)
for fmu in (plant, controller):
    fmu.terminate()
    fmu.freeInstance()
print(json.dumps(rows))
'''


def test_a_closed_loop_on_fmpys_fmu2slave_is_the_masters_gauss_seidel_run(plain_python, fmu_dir, tmp_path):
    """The paper's step test to t = 6 s, written on FMU2Slave in the plain host, against `api.run`: the same
    FMUs, the same order of calls, the same numbers to the last bit."""
    steps = 2000
    rows = np.array(run_plain(plain_python, LOOP, fmu_dir / "HydraulicActuator.fmu",
                              fmu_dir / "VSCForceController.fmu", steps, H, tmp_path=tmp_path))
    ours = api.run(stop_time=steps * H, build_dir=fmu_dir)
    expected = np.column_stack([ours[f"plant.{n}"] for n in ("F", "v", "p_i", "p_o")] + [ours["controller.u"]])
    assert rows.shape == expected.shape == (steps + 1, 5)
    assert np.ptp(rows[:, 0]) > 10   # the force follows the step at 5 s
    assert np.array_equal(rows, expected)


TWO_BUILDS = '''
import json, shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
paths, steps, h = sys.argv[1:3], int(sys.argv[3]), float(sys.argv[4])
def start(i):
    md = read_model_description(paths[i])
    folder = extract(paths[i])
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"p{i}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([vr["u"]], [1.0])
    return fmu, vr["F"], folder
def stop(fmu, folder):   # as simulate_fmu does: the unzip folder goes
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(folder)
def run(order, together):
    fmus = {i: start(i) for i in order} if together else {}
    got = {i: [] for i in order}
    for i in order:
        fmu, F, folder = fmus[i] if together else start(i)
        for k in range(steps):
            fmu.doStep(k * h, h)
            got[i].append(fmu.getReal([F])[0])
        if not together:
            stop(fmu, folder)
    for fmu, _, folder in fmus.values():
        stop(fmu, folder)
    return got
runs = [run([0, 1], False), run([1, 0], False), run([1, 0], True)]
print(json.dumps([[r[i] for r in runs] for i in (0, 1)]))
'''


def test_two_builds_of_the_plant_that_differ_in_one_constant_each_run_their_own(plain_python, fmu_dir, tmp_path,
                                                                                 monkeypatch):
    """A second plant built from sources whose supply pressure default differs: in one plain process, one after
    the other in both orders (each unzip folder removed after its run, as simulate_fmu does) and both alive at
    once, each gives the numbers of its own constant, to the bit."""
    source = build._package_dir("hydraulic_vsc.plant")
    changed = tmp_path / "plant"
    changed.mkdir()
    for f in source.glob("*.p*"):
        (changed / f.name).write_bytes(f.read_bytes())
    text = (changed / "parameters.py").read_text()
    assert "_p(2650 * PSI," in text
    (changed / "parameters.py").write_text(text.replace("_p(2650 * PSI,", "_p(2000 * PSI,"))
    original = build._package_dir
    monkeypatch.setattr(build, "_package_dir",
                        lambda name: changed if name == "hydraulic_vsc.plant" else original(name))
    other = build.build("HydraulicActuator", tmp_path / "other", compiled=False)
    monkeypatch.undo()
    ours = fmu_dir / "HydraulicActuator.fmu"
    assert build.package_of(other) != build.package_of(ours)
    steps = 40
    got = run_plain(plain_python, TWO_BUILDS, ours, other, steps, H, tmp_path=tmp_path)
    for runs, p_s in zip(got, (PlantParameters().p_s, 2000 * PSI)):
        model = HydraulicActuator(PlantParameters(p_s=p_s))
        model.set_command(1.0)
        expected = []
        for _ in range(steps):
            model.advance(H)
            expected.append(model.outputs["F"])
        assert np.ptp(expected) > 100
        for run in runs:
            assert run == expected, p_s
