"""FMUs that fail mid-run: Discard, Error and Fatal in the master's process and in worker processes
(--isolate), a segfault that only isolation survives, a hang stopped by --timeout, a worker that dies
with its master. The failing FMU is C (tests/fmus_c/Faulty.c), built with gcc (conftest.py)."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.master import CoSimulation, RunFailed


def cli(*args, cwd, timeout=120, env=None):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout, env=env)


def scenario(folder, fmu, mode, fail_at=0.05):
    path = folder / "faulty.json"
    path.write_text(json.dumps({"fmus": {"f": str(fmu)}, "parameters": {"f.mode": mode, "f.fail_at": fail_at},
                                "step": 0.01, "stop_time": 1.0}))
    return path


@pytest.mark.parametrize("isolate", [False, True])
@pytest.mark.parametrize("mode,status,text", [(1, "discard", "cannot take this step"),
                                              (2, "error", "an error on purpose"),
                                              (3, "fatal", "a fatal error on purpose")])
def test_failed_status_names_fmu_time_and_log(faulty, isolate, mode, status, text):
    with pytest.raises(RunFailed) as e:
        CoSimulation({"f": faulty}, parameters={"f.mode": mode}, isolate=isolate).run(0.01, 1.0)
    assert str(e.value) == f"f: doStep returned {status} at t = 0.05 s: {text}"
    res = e.value.results
    assert not res.complete and len(res.time) == 6 and np.array_equal(res["f.y"], res.time)
    assert res.log["f"] == [(status.upper(), text)]


@pytest.mark.parametrize("isolate", [False, True])
def test_a_nan_output_stops_the_run(faulty, isolate):
    with pytest.raises(RunFailed) as e:
        CoSimulation({"f": faulty}, parameters={"f.mode": 6}, isolate=isolate).run(0.01, 1.0)
    assert str(e.value) == "f.y is nan at t = 0.06 s" and len(e.value.results.time) == 6


def test_segfault_is_a_message_with_isolate(faulty):
    with pytest.raises(RunFailed) as e:
        CoSimulation({"f": faulty}, parameters={"f.mode": 4}, isolate=True).run(0.01, 1.0)
    assert str(e.value) == "f: the FMU's worker process died (killed by SIGSEGV) during doStep at t = 0.05 s"
    assert len(e.value.results.time) == 6


def test_segfault_kills_master_without_isolate_and_not_with_it(tmp_path, faulty):
    path = scenario(tmp_path, faulty, 4)
    bare = cli("run", str(path), "--out", "bare.csv", cwd=tmp_path)
    assert bare.returncode == -signal.SIGSEGV   # what --isolate is for
    done = cli("run", str(path), "--isolate", "--out", "r.csv", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "killed by SIGSEGV" in done.stderr and "Traceback" not in done.stderr
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert lines[0] == "time,f.u,f.y" and len(lines) == 1 + 6 + 1 and lines[-1].startswith("# incomplete: f: the FMU")


def test_hang_is_stopped_by_timeout_and_leaves_no_files_behind(tmp_path, faulty):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    started = time.perf_counter()
    done = cli("run", str(scenario(tmp_path, faulty, 5)), "--timeout", "0.5", "--out", "r.csv", cwd=tmp_path,
               env={**os.environ, "TMPDIR": str(scratch)})
    assert done.returncode == 1, done.stderr
    assert "f: doStep did not return within 0.5 s at t = 0.05 s; its worker process was killed" in done.stderr
    assert time.perf_counter() - started < 60   # not a hang (a generous bound: spawning Pythons on a busy CI)
    assert (tmp_path / "r.csv").read_text().splitlines()[-1].startswith("# incomplete")
    # the killed worker's unzipped FMU is gone too: the project's temporary root stays, empty
    assert [p.relative_to(scratch).parts[0] for p in scratch.rglob("*")] == [f"hydraulic-vsc-{os.getuid()}"]


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_bad_timeout_is_one_line(tmp_path, faulty, value):
    done = cli("run", str(scenario(tmp_path, faulty, 0)), "--timeout", value, cwd=tmp_path)
    assert done.returncode == 2 and "timeout must be a positive number" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def _children(pid):
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _workers_of(master):
    """The worker processes of a running CLI process, once it has started them; fails with what the CLI said
    if it ends first."""
    deadline = time.monotonic() + 60
    while not _children(master.pid) and master.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = _children(master.pid)
    if not workers:
        master.kill()
        _, err = master.communicate()
        raise AssertionError(f"the worker never started (exit {master.returncode}): {err!r}")
    return workers


def _alive(pid):
    """Running, or sleeping: not gone and not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the worker's death signal is Linux's prctl")
def test_worker_dies_with_its_master_even_when_hung(tmp_path, faulty):
    master = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.cli", "run", str(scenario(tmp_path, faulty, 5)),
                               "--isolate", "--out", "r.csv"], cwd=tmp_path, stderr=subprocess.PIPE)
    workers = _workers_of(master)
    time.sleep(1.0)   # let it reach the hang
    master.kill()
    master.wait()
    deadline = time.monotonic() + 10
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(map(_alive, workers))


def test_a_second_sigterm_ends_a_run_whose_isolated_fmu_hangs(tmp_path, faulty):
    """The first SIGTERM waits for the exchange in progress, which never ends; the second interrupts the
    wait: the rows so far are written, marked incomplete, and the hung worker is killed, not left behind."""
    master = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.cli", "run", str(scenario(tmp_path, faulty, 5)),
                               "--isolate", "--out", "r.csv"], cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    workers = _workers_of(master)
    time.sleep(1.0)   # let it reach the hang
    master.send_signal(signal.SIGTERM)
    time.sleep(0.5)
    master.send_signal(signal.SIGTERM)
    _, err = master.communicate(timeout=60)
    assert master.returncode == 130, err
    assert (tmp_path / "r.csv").read_text().splitlines()[-1].startswith("# incomplete: interrupted")
    assert workers and not any(map(_alive, workers))


def test_isolated_run_equals_in_process_run_bit_for_bit(fmu_dir):
    here = api.run(stop_time=5.5, build_dir=fmu_dir)   # through the reference step at 5 s
    there = api.run(stop_time=5.5, build_dir=fmu_dir, isolate=True)
    assert here.names() == there.names() and here["plant.F"].max() > 10
    for name in here.names():
        assert np.array_equal(here[name], there[name]), name


def test_a_sweep_with_isolate_records_the_segfault_and_goes_on(tmp_path, faulty):
    done = cli("sweep", str(scenario(tmp_path, faulty, 0)), "--vary", "f.mode=0,4,0", "--isolate", "--workers", "1",
               "--out-dir", "sw", "--keep", "all", "--format", "csv", cwd=tmp_path)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    import csv
    with open(tmp_path / "sw" / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]   # no F_d: no metrics, and no complaint
    assert "(killed by SIGSEGV) during doStep at t = 0.05 s" in rows[1]["error"]
    assert len((tmp_path / "sw" / "runs" / "run-002.csv").read_text().splitlines()) == 1 + 101   # after the crash


def test_a_local_sweep_whose_worker_a_segfault_kills_goes_on_and_only_that_run_fails(tmp_path, faulty,
                                                                                       monkeypatch):
    """Without --isolate, the run that segfaults kills its worker and breaks the pool, failing every run the
    pool held: a new pool makes those again one at a time, so the crashing run, alone when its worker dies
    again, and once more, fails with the signal (its settings in its row), and the others, its batch's too, end
    ok. A sweep resumed with only that run to make makes it in a worker too, and goes on."""
    from hydraulic_vsc import sweep
    from hydraulic_vsc.sweep import execution
    modes = [0] * 60 + [4] + [0] * 20
    crash = tmp_path / "crash.json"
    crash.write_text(json.dumps({"fmus": {"f": str(faulty)}, "parameters": {"f.fail_at": 0.05}, "step": 0.01,
                                 "stop_time": 0.2, "sweep": {"f.mode": modes}}))
    sent = []
    dispatch = execution.Pool._dispatch
    monkeypatch.setattr(execution.Pool, "_dispatch", lambda self, tasks: sent.append(
        (self.pool, [t[0] for t in tasks])) or dispatch(self, tasks))
    rows, table = sweep.run(str(crash), out_dir=tmp_path / "crash", workers=2)
    crasher = modes.index(4)
    held = [(pool, batch) for pool, batch in sent if crasher in batch]
    assert len(held) == 3 and len(held[0][1]) > 1 and held[1][1] == held[2][1] == [crasher]   # a batch, then alone
    assert len({id(pool) for pool, _ in held}) == 3   # each time in a new pool
    assert rows[crasher]["status"] == "failed" and rows[crasher]["f.mode"] == 4
    assert rows[crasher]["error"] == "its worker process died (killed by SIGSEGV) during the run, each of the 2 " \
                                     "times alone"
    assert [r["status"] for i, r in enumerate(rows) if i != crasher] == ["ok"] * (len(modes) - 1)
    assert [r["run"] for r in sweep.read_table(table)] == list(range(len(modes)))
    resumed = cli("sweep", str(crash), "--workers", "2", "--out-dir", "crash", "--resume", cwd=tmp_path)
    assert resumed.returncode == 1 and "1 of 81 runs failed" in resumed.stderr, resumed.stderr
    assert sweep.read_table(table)[crasher]["status"] == "failed"


def test_a_batch_its_breaking_pool_never_tells_of_is_made_again(tmp_path, faulty, monkeypatch):
    """CPython 3.11's process pool can leave a future submitted as the pool breaks pending for ever (a race in
    its submit): here the batch sent after the crasher's, before the pool breaks, gets such a future. Once the
    broken pool is shut down it is failed with it, and its runs are made again with the others."""
    import threading
    from concurrent.futures import Future

    from hydraulic_vsc import sweep
    from hydraulic_vsc.sweep import execution
    modes = [0] * 60 + [4] + [0] * 40
    crash = tmp_path / "crash.json"
    crash.write_text(json.dumps({"fmus": {"f": str(faulty)}, "parameters": {"f.fail_at": 0.05}, "step": 0.01,
                                 "stop_time": 0.2, "sweep": {"f.mode": modes}}))
    crasher, orphaned, crash_pool = modes.index(4), [], []
    dispatch = execution.Pool._dispatch

    def racing(self, tasks):
        if crash_pool and not orphaned and self.pool is crash_pool[0]:
            orphaned.extend(t[0] for t in tasks)
            return Future()   # never told, as the race leaves it
        if crasher in [t[0] for t in tasks] and not crash_pool:
            crash_pool.append(self.pool)
        return dispatch(self, tasks)
    monkeypatch.setattr(execution.Pool, "_dispatch", racing)
    done = []
    sweeping = threading.Thread(target=lambda: done.append(sweep.run(str(crash), out_dir=tmp_path / "c", workers=2)),
                                daemon=True)
    sweeping.start()
    sweeping.join(120)
    assert done, "the sweep waits for ever on the batch its broken pool never told of"
    rows = done[0][0]
    assert orphaned and crasher not in orphaned
    assert [r["status"] for i, r in enumerate(rows) if i != crasher] == ["ok"] * (len(modes) - 1)
    assert rows[crasher]["status"] == "failed"
