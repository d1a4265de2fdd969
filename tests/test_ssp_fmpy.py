"""The exported system in plain fmpy: after `hydraulic-vsc export-ssp --out sys.ssp`, fmpy's simulate_ssp with no
parameter_set runs it as our master does under jacobi (fmpy's algorithm), the reference step and the parameters
included. fmpy runs in a process that can import only fmpy and what fmpy needs (numpy, lxml, attrs): neither
this project nor pythonfmu from the venv."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api

H, STOP = 0.003, 6.0   # the baseline's step at 5 s, and 1 s of its response
SITE = Path(np.__file__).parent.parent
FMPY_ONLY = ("fmpy", "numpy", "numpy.libs", "lxml", "attr", "attrs")

SCRIPT = """
import sys
sys.path[:] = [{plain!r}] + [p for p in sys.path if 'site-packages' not in p and p not in ('', '.')]
from fmpy.ssp.simulation import simulate_ssp
for name in ('hydraulic_vsc', 'pythonfmu'):
    try:
        __import__(name)
        raise SystemExit(name + ' is importable: not a plain fmpy environment')
    except ImportError:
        pass
import numpy as np
result = simulate_ssp('sys.ssp', stop_time={stop!r}, step_size={step!r})
np.save('fmpy.npy', np.column_stack([result[n] for n in {names!r}]))
"""


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """A folder holding only fmpy and its dependencies (links into this venv's site-packages)."""
    folder = tmp_path_factory.mktemp("plain-fmpy")
    for name in FMPY_ONLY:
        if (SITE / name).exists():
            (folder / name).symlink_to(SITE / name)
    return folder


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def fmpy_run(plain, folder, names):
    script = SCRIPT.format(plain=str(plain), stop=STOP, step=H, names=names)
    done = subprocess.run([sys.executable, "-S", "-c", script], capture_output=True, text=True, cwd=folder,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return np.load(folder / "fmpy.npy")


@pytest.mark.parametrize("settings", [[], ["--set", "plant.valve_dynamics=false", "--set",
                                           "controller.K_sigma=1000", "--set", "plant.k_e=150000"]])
def test_plain_fmpy_runs_the_exported_system_as_we_do(tmp_path, fmu_dir, plain, settings):
    done = cli("export-ssp", *settings, "--build-dir", str(fmu_dir), "--out", "sys.ssp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    names = ["source_controller_F_d.y", "plant.F", "plant.x", "plant.p_i", "controller.u"]
    theirs = fmpy_run(plain, tmp_path, names)
    given = {k: v for k, v in (s.split("=") for s in settings[1::2])}
    ours = api.run(set={k: (v == "true") if v in ("true", "false") else float(v) for k, v in given.items()},
                   coupling="jacobi", stop_time=STOP + 2 * H, build_dir=fmu_dir)
    # fmpy labels a row with the time its step starts and records the values at its end
    n = len(theirs)
    mine = np.column_stack([ours[name.replace("source_controller_F_d.y", "controller.F_d")][1:n + 1]
                            for name in names])
    assert n >= round(STOP / H) - 1
    assert theirs[:, 0].max() == 1000.0 and np.ptp(mine[:, 1]) > 50, "the reference step must be in the run"
    error = (np.abs(mine - theirs).max(axis=0) / np.ptp(mine, axis=0)).max()
    assert error < 1e-9, error
    if settings:   # a Boolean false and the others reached the FMUs: not the default system's answer
        default = api.run(coupling="jacobi", stop_time=STOP + 2 * H, build_dir=fmu_dir)
        assert np.abs(default["plant.F"][1:n + 1] - theirs[:, 1]).max() > 10
