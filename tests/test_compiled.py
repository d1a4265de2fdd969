"""The plant FMU's compiled kernel (hydraulic_vsc.compiled: plant/model.py and integrator.py through Cython
and gcc): the FMU says which kernel it carries, and its numbers are the Python plant's. test_plant's
test_fmu_matches_model compares the session's plant FMU with the Python module bit for bit as well."""
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from hydraulic_vsc import api, build, compiled
from hydraulic_vsc.master import FMU

COMPILES = compiled.available()[0]


def test_the_plant_fmu_says_which_kernel_it_carries(fmu_dir):
    tool = FMU(fmu_dir / "HydraulicActuator.fmu", "plant").md.generationTool
    res = api.run(build_dir=fmu_dir, stop_time=0.03)
    if COMPILES:
        assert "plant kernel compiled (Cython" in tool
        assert ("OK", "plant kernel: compiled") in res.log["plant"]
    else:
        assert ("OK", "plant kernel: Python") in res.log["plant"]


@pytest.mark.skipif(not COMPILES, reason="no Cython or gcc: the plant FMU carries the Python kernel only")
def test_compiled_and_python_plant_fmus_give_the_same_numbers(fmu_dir, tmp_path):
    python_plant = build.build("HydraulicActuator", tmp_path, compiled=False)
    assert "plant kernel Python" in FMU(python_plant, "plant").md.generationTool
    ours = api.run(build_dir=fmu_dir, stop_time=6.0)
    theirs = api.run(swap={"plant": python_plant}, build_dir=fmu_dir, stop_time=6.0)
    assert ("OK", "plant kernel: Python") in theirs.log["plant"]
    for name in ours.columns:   # the bar: 1e-12 of each signal's range (measured: equal to the bit)
        a, b = ours[name], theirs[name]
        span = np.ptp(b) or 1.0
        assert np.max(np.abs(a - b)) <= 1e-12 * span, name


# Runs the same plants through the FMU's kernel (<its package>.plant, from the unzipped FMU on sys.path) and the
# Python module, and prints the count of states compared; exits non-zero at the first that differs in a bit.
_SAME_BITS = r"""
import importlib, math, sys
sys.path.insert(0, sys.argv[1])
fmu_kernel = importlib.import_module(sys.argv[2] + ".plant")
import hydraulic_vsc.plant as python_kernel
assert fmu_kernel.kernel() == "compiled" and python_kernel.kernel() == "Python"
cases = [(dict(), True, 1e-6, 0.003), (dict(), False, 1e-4, 0.003), (dict(), True, 1e-9, 0.001),
         (dict(p_s=3e6, k_e=0.0), True, 1e-6, 0.02), (dict(beta=2e10), True, 1e-6, 0.003),
         (dict(m_a=500.0, k_e=0.0, d=0.0), False, 1e-6, 0.003), (dict(m_a=500.0, k_e=0.0, d=0.0), True, 1e-6, 0.003)]
compared = cavitated = 0
for params, valve_dynamics, tol, h in cases:
    plants = [k.HydraulicActuator(k.PlantParameters(**params), valve_dynamics=valve_dynamics, tolerance=tol)
              for k in (fmu_kernel, python_kernel)]
    for n in range(1000):
        # a sine with bursts to the valve's limit; the heavy load coasts against a closed valve
        u = 2 * math.sin(n / 5) + (n % 37 < 5) * 8
        if params.get("m_a"):
            u = 10.0 if n < 60 else (-10.0 if n < 62 else 0.0)
        for m in plants:
            m.stuck = n == 120 and valve_dynamics or m.stuck
            m.set_command(u)
            m.advance(h)
        a, b = plants
        if (a.y, a.outputs, a._solver.h) != (b.y, b.outputs, b._solver.h):
            sys.exit(f"{params} {valve_dynamics} {tol} {h}: step {n} differs: {a.y} against {b.y}")
        compared += 1
        cavitated += min(b.y[2], b.y[3]) <= b.params.p_cav
print(compared, cavitated)
"""


@pytest.mark.skipif(not COMPILES, reason="no Cython or gcc: the plant FMU carries the Python kernel only")
def test_the_fmus_kernel_is_the_python_module_to_the_bit(fmu_dir, tmp_path):
    """States, outputs and the remembered step size, at every step of plants that reach the valve's limits,
    cavitate, stick, run stiff or at tight and loose tolerances: the compiled kernel does the Python kernel's
    floating-point operations in the same order (a sum reassociated, or x ** 2 made x * x by gcc, shows here)."""
    package = build.package_of(fmu_dir / "HydraulicActuator.fmu")
    with zipfile.ZipFile(fmu_dir / "HydraulicActuator.fmu") as z:
        z.extractall(tmp_path, [n for n in z.namelist() if n.startswith(f"resources/{package}/")])
    done = subprocess.run([sys.executable, "-c", _SAME_BITS, str(tmp_path / "resources"), package],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    compared, cavitated = map(int, done.stdout.split())
    assert compared == 7 * 1000 and cavitated > 0


def test_a_broken_cython_gives_the_python_kernel_and_says_why(tmp_path):
    """Cython that is found but fails to import (a broken install): `build` still makes the plant FMU, with the
    Python kernel, and prints why."""
    broken = tmp_path / "site" / "Cython"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('broken on purpose')\n")
    env = {**os.environ, "PYTHONPATH": str(broken.parent)}
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "build", "--out-dir", str(tmp_path / "b")],
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert "HydraulicActuator.fmu (plant kernel: Python (no Cython (ImportError" in done.stdout
    assert build.kernel_of(tmp_path / "b" / "HydraulicActuator.fmu").startswith("Python (no Cython")
