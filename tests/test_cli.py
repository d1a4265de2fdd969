"""The command line as a user runs it: real processes, real files."""
import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_run_baseline_writes_csv(tmp_path, fmu_dir):
    done = cli("run", "--build-dir", str(fmu_dir), "--out", "r.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "r.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    for name in ("time", "plant.F", "plant.x", "plant.v", "plant.p_i", "plant.p_o", "plant.x_sp", "plant.u",
                 "controller.u", "controller.u_c", "controller.u_n", "controller.sigma", "controller.F_d"):
        assert name in header
    data = np.array(rows[1:], dtype=float)
    assert len(data) == 3334 and data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(9.999)
    t, F_d = data[:, 0], data[:, header.index("controller.F_d")]
    assert np.all(F_d[t < 5] == 0) and np.all(F_d[t >= 5] == 1000)
    assert "plant.F" in done.stdout and "real time" in done.stdout


def test_set_swap_and_api_agree(tmp_path, fmu_dir):
    """--set and --plant reach the FMUs: the CLI's CSV equals an API run with the same settings."""
    done = cli("run", "--build-dir", str(fmu_dir), "--plant", str(fmu_dir / "HydraulicActuator.fmu"),
               "--set", "plant.valve_dynamics=false", "--set", "controller.K_sigma=3000", "--stop-time", "5.6",
               "--out", "r.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    data = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True, deletechars="")
    res = api.run(set={"plant.valve_dynamics": False, "controller.K_sigma": 3000.0}, stop_time=5.6,
                  build_dir=fmu_dir)
    assert np.allclose(data["plant.F"], res["plant.F"], rtol=0, atol=1e-9)
    default = api.run(stop_time=5.6, build_dir=fmu_dir)
    assert np.abs(default["plant.F"] - res["plant.F"]).max() > 10


@pytest.mark.parametrize("args,message", [
    (["--set", "plant.beta=-1"], "beta must be > 0"),   # a strict bound: the tool's annotation, not a min
    (["--set", "plant.beta=nan"], "plant.beta must be finite"),
    (["--set", "plant.V_i=0"], "V_i must be > 0"),
    (["--set", "plant.m_a=-3"], "m_a must be > 0"),
    (["--set", "plant.d=-3"], "plant.d must be >= 0"),   # a declared min: checked before the run
    (["--set", "controller.reaching_law=4"], "reaching_law must be <= 3"),
    (["--set", "controller.structure=2", "--set", "controller.gain_form=2"], "gain_form must be 1 with structure 2"),
    (["--set", "plant.bogus=1"], "has no variable 'bogus'"),
    (["--set", "controller.gain_form=1.5"], "is Integer"),
    (["--set", "plant.valve_dynamics=maybe"], "is Boolean"),
    (["--plant", "missing.fmu"], "FMU file not found"),
    (["--plant", "notanfmu.fmu"], "not a readable FMU"),
    (["--controller", "PLANT"], "controller.F is output, expected input"),
    (["--step", "0"], "step must be > 0"),
    (["--step", "-0.001"], "step must be > 0"),
    (["--stop-time", "-1"], "must be after start time"),
    (["nosuch.json"], "scenario not found"),
    (["bad.json"], "not valid JSON"),
])
def test_bad_input_one_line_error(tmp_path, fmu_dir, args, message):
    (tmp_path / "notanfmu.fmu").write_text("hello")
    (tmp_path / "bad.json").write_text("{oops")
    args = [str(fmu_dir / "HydraulicActuator.fmu") if a == "PLANT" else a for a in args]
    done = cli("run", "--build-dir", str(fmu_dir), "--out", "r.csv", *args, cwd=tmp_path)
    assert done.returncode in (1, 2)
    lines = done.stderr.strip().splitlines()
    assert lines[-1].startswith("hydraulic-vsc:") and message in lines[-1], done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "r.csv").exists()


def test_build_and_info(tmp_path):
    done = cli("build", "--out-dir", "b", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    from hydraulic_vsc.build import FMUS
    assert sorted(p.name for p in (tmp_path / "b").glob("*.fmu")) == sorted(f"{m}.fmu" for m in FMUS)
    info = cli("info", "b/VSCForceController.fmu", cwd=tmp_path)
    assert info.returncode == 0 and "K_sigma" in info.stdout and "sigma" in info.stdout
    for fmu in FMUS:
        check = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", f"b/{fmu}.fmu"],
                               capture_output=True, text=True, cwd=tmp_path)
        assert "No problems found" in check.stdout, check.stdout + check.stderr
        fmutool = Path(sys.executable).with_name("fmutool")
        if fmutool.exists():  # fmu-manipulation-toolbox, a test dependency
            check = subprocess.run([str(fmutool), "-input", f"b/{fmu}.fmu", "-check"], capture_output=True,
                                   text=True, cwd=tmp_path)
            out = check.stdout + check.stderr
            assert "No semantic error" in out and "compliant with FMI-2.0" in out and "ERROR" not in out, out


def test_sigterm_keeps_the_rows_so_far_marked_incomplete(tmp_path, fmu_dir):
    """A run stopped by SIGTERM writes the rows computed so far under the final name, ending with a
    '# incomplete' line, and exits with 130; nothing is left under a temporary name."""
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(fmu_dir),
                             "--stop-time", "600", "--out", "r.csv"], cwd=tmp_path, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(3.0)   # imports and FMU loading take about 0.4 s; then about 20 s of simulated time a second
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted after t =" in err and "(incomplete)" in err
    text = (tmp_path / "r.csv").read_text()
    assert text.rstrip().splitlines()[-1].startswith("# incomplete: interrupted after t = ")
    partial = api.read_csv(tmp_path / "r.csv")
    assert 100 < len(partial.time) < 200_000 and np.all(np.diff(partial.time) > 0)
    assert not list(tmp_path.glob(".*partial"))


def test_a_run_leaves_no_temporary_folders(tmp_path, fmu_dir):
    """The FMUs are unzipped into the temporary folder and removed at exit, though the CLI ends with os._exit."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(fmu_dir),
                           "--stop-time", "0.3", "--out", "r.csv"], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, "TMPDIR": str(scratch)}, timeout=120)
    assert done.returncode == 0, done.stderr
    # the project's temporary root stays, empty: the run's session folder went with it
    assert [p.relative_to(scratch).parts for p in scratch.rglob("*")] == [(f"hydraulic-vsc-{os.getuid()}",)]


def test_plots_without_a_reference_step_and_of_foreign_files(tmp_path, fmu_dir):
    done = cli("run", "--build-dir", str(fmu_dir), "--stop-time", "1", "--out", "r.csv", "--plot", "p.png",
               cwd=tmp_path)
    assert done.returncode == 0 and (tmp_path / "p.png").is_file() and "no metrics" in done.stderr
    (tmp_path / "other.csv").write_text("time,plant.F\n0,0\n1,1\n")
    bad = cli("plot", "other.csv", cwd=tmp_path)
    assert bad.returncode == 2 and "needs the column controller.F_d" in bad.stderr and "Traceback" not in bad.stderr
    (tmp_path / "table.csv").write_text("a,b\n1,2\n")
    bad = cli("plot", "table.csv", cwd=tmp_path)
    assert bad.returncode == 2 and "is not a sweep table" in bad.stderr


def test_rows_are_written_as_the_run_goes_and_a_killed_run_leaves_no_final_file(tmp_path, fmu_dir):
    """SIGKILL cannot be caught: the rows flushed so far stay in .r.csv.partial, and r.csv, the final name,
    never holds a half-written file."""
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(fmu_dir),
                             "--stop-time", "600", "--out", "r.csv"], cwd=tmp_path, stderr=subprocess.DEVNULL)
    time.sleep(3.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert not (tmp_path / "r.csv").exists()
    lines = (tmp_path / ".r.csv.partial").read_text().splitlines()
    assert lines[0].startswith("time,") and len(lines) > 500
    assert len(lines[1].split(",")) == len(lines[0].split(","))


def test_the_wheel_installs_one_top_level_name(tmp_path):
    """pip puts only hydraulic_vsc into site-packages: the model folders go inside its namespace, not beside it."""
    import zipfile
    import shutil
    source = tmp_path / "source"   # a copy: building in place would leave build/lib and egg-info behind
    shutil.copytree(Path(__file__).parent.parent, source,
                    ignore=shutil.ignore_patterns(".git", "build", "__pycache__", "*.egg-info", ".hypothesis"))
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                           "-w", str(tmp_path), str(source)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    wheel, = tmp_path.glob("hydraulic_vsc-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"hydraulic_vsc"}
    for module in ("plant/model.py", "controller/law.py", "hvsc_spec/signals.py", "fmu_src/fmi2.py",
                   "fmu_src/fmi3.py", "fmu_src/declared.py", "fmu_src/shim/hvsc_shim.c"):
        assert f"hydraulic_vsc/{module}" in names
