"""Many runs in one process: pythonfmu's sys.path entries, the FMUs' modules, memory, and temporary folders.

pythonfmu's binary puts an FMU's resources folder on sys.path at every instantiation and imports the
FMU's modules into the one sys.modules of the process; master.pythonfmu_hygiene undoes that. The small
FMUs here are plain pythonfmu FMUs (no project helper), built in the test: a module of their resources
imported at instantiation (`versioned`) and one imported by do_step (`lazy_part`).
"""
import os
import signal
import subprocess
import sys
import textwrap
import time

from hydraulic_vsc import api
from hydraulic_vsc.endurance import rss
from hydraulic_vsc.master import CoSimulation
from hydraulic_vsc.master.unzip import remove_stale, root

SCRIPT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

import versioned


class TestVersion(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y, self.z = float(versioned.VALUE), 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("z", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        import lazy_part   # first imported here, after the instantiation took the folder off sys.path
        self.z = float(lazy_part.VALUE)
        return True
'''


def build_version(folder, value, lazy):
    """TestVersion.fmu in `folder`: y = `value` from its module versioned, z = `lazy` from lazy_part."""
    stage = folder / "stage"
    stage.mkdir(parents=True, exist_ok=True)
    (stage / "TestVersion.py").write_text(SCRIPT)
    (stage / "versioned.py").write_text(f"VALUE = {value}\n")
    (stage / "lazy_part.py").write_text(f"VALUE = {lazy}\n")
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / "TestVersion.py"), "-d",
                    str(folder), str(stage / "versioned.py"), str(stage / "lazy_part.py")],
                   check=True, capture_output=True, cwd=stage)
    return folder / "TestVersion.fmu"


def outputs(fmus):
    res = CoSimulation(fmus).run(0.01, 0.03)
    return {name: float(res[name][-1]) for name in res.names() if name != "time"}


def test_a_rebuilt_fmu_runs_its_new_code_and_sys_path_stays(tmp_path):
    path = build_version(tmp_path, 1, 10)
    before = list(sys.path)
    assert outputs({"a": path}) == {"a.y": 1.0, "a.z": 10.0}
    assert sys.path == before
    time.sleep(0.01)   # a new mtime: the master unzips the new file to a new folder
    build_version(tmp_path, 2, 20)
    assert outputs({"a": path}) == {"a.y": 2.0, "a.z": 20.0}   # not the modules of the first folder
    assert sys.path == before
    assert "lazy_part" in sys.modules   # imported by do_step with the folder off sys.path


def test_the_users_own_modules_of_the_same_names_survive_a_run(tmp_path, monkeypatch):
    """A script's own `versioned`, imported before, is the script's again after a run of an FMU that bundles a
    module of that name, and the FMU still gets its own (y)."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "versioned.py").write_text("VALUE = 'mine'\n")
    monkeypatch.syspath_prepend(str(mine))
    monkeypatch.delitem(sys.modules, "versioned", raising=False)
    import versioned
    assert outputs({"a": build_version(tmp_path / "fmu", 3, 30)}) == {"a.y": 3.0, "a.z": 30.0}
    assert sys.modules["versioned"] is versioned and versioned.VALUE == "mine"


def test_two_fmus_with_the_same_module_names_import_their_own(tmp_path):
    one, two = build_version(tmp_path / "one", 1, 10), build_version(tmp_path / "two", 2, 20)
    got = outputs({"a": one, "b": two})
    # each instantiation imports its own `versioned`; a's first step imports lazy_part from a's folder
    assert got["a.y"] == 1.0 and got["b.y"] == 2.0 and got["a.z"] == 10.0
    assert outputs({"b": two}) == {"b.y": 2.0, "b.z": 20.0}   # not a's lazy_part, left in sys.modules
    assert outputs({"a": one}) == {"a.y": 1.0, "a.z": 10.0}


def test_three_hundred_runs_leave_sys_path_modules_and_memory_flat(fmu_dir):
    sc = api.load_scenario()
    for _ in range(100):   # the first runs import and allocate what later runs reuse (and the heap grows)
        api.run(sc, stop_time=0.03, build_dir=fmu_dir)
    path, modules, before = len(sys.path), len(sys.modules), rss()
    for _ in range(300):
        api.run(sc, stop_time=0.03, build_dir=fmu_dir)
    assert len(sys.path) == path
    assert len(sys.modules) == modules
    # before the hygiene and the thin scripts: 37 kB a run (11 MB here); measured since: about 3 kB a run,
    # pythonfmu's own leak per instantiation (see hydraulic_vsc/build.py, STUB)
    assert rss() - before < 300 * 20e3


HOLD = textwrap.dedent('''
    import sys, time
    from hydraulic_vsc.master.unzip import session_folder
    print(session_folder(), flush=True)
    time.sleep(600)
''')


def test_a_killed_run_leaves_its_folder_until_the_next_start_and_live_ones_stay(tmp_path, fmu_dir):
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    live = subprocess.Popen([sys.executable, "-c", HOLD], stdout=subprocess.PIPE, text=True, env=env)
    killed = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(fmu_dir),
                               "--stop-time", "3000", "--out", str(tmp_path / "r.csv")], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        live_folder = live.stdout.readline().strip()
        base = tmp_path / root().name
        deadline = time.monotonic() + 60
        while not list(base.glob(f"{killed.pid}-*/hvsc_VSCForceController_*/resources")):
            assert time.monotonic() < deadline and killed.poll() is None, "the run never unzipped its FMUs"
            time.sleep(0.05)
        killed.send_signal(signal.SIGKILL)
        killed.wait()
        stale = list(base.glob(f"{killed.pid}-*"))
        assert len(stale) == 1 and stale[0].is_dir()   # SIGKILL: no exit handler ran
        done = subprocess.run([sys.executable, "-c", "from hydraulic_vsc.master.unzip import session_folder as s; "
                               "print(s())"], capture_output=True, text=True, env=env, check=True)
        assert not stale[0].exists()                                  # the dead run's folder went
        assert os.path.isdir(live_folder)                             # the live process's stayed
        assert not os.path.exists(done.stdout.strip())                # and the new one's went at its exit
    finally:
        live.kill()
        killed.kill()
        live.wait()


def test_a_folder_being_made_goes_only_when_its_process_is_dead(tmp_path):
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    dead, live = int(gone.stdout), os.getppid()   # a pid whose process has ended; one that is running
    for pid in (dead, live):
        (tmp_path / f".{pid}-x").mkdir()   # no lock yet: the name alone tells its process
    assert remove_stale(tmp_path) == 1
    assert [p.name for p in tmp_path.iterdir()] == [f".{live}-x"]
