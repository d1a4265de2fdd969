"""Every way of interrupting a sweep, through a pseudo-terminal as a user's terminal gives it: the table is
written with every finished run, the runs stopped are marked not run, the exit status is 130, and --resume
completes the table."""
import fcntl
import json
import os
import pty
import select
import signal
import struct
import subprocess
import sys
import termios
import time

import psutil
import pytest

from hydraulic_vsc import api, sweep

RUNS = 300


def scenario_file(tmp_path):
    """300 runs of 0.3 s (a few tens of ms each): several seconds of sweep on two workers."""
    sc = json.loads((api.load_scenario().folder / "baseline.json").read_text())
    sc.update(signals={"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}},
              parameters={"plant.valve_dynamics": False}, stop_time=0.3,
              sweep={"controller.K_sigma": [1000 + k for k in range(RUNS)]})
    path = tmp_path / "many.json"
    path.write_text(json.dumps(sc))
    return path


def in_terminal(args, cwd):
    """(pid, master fd) of the command started in a new pseudo-terminal of 24 x 80 (a new one has 0 columns,
    where a progress bar draws nothing), as its foreground process group."""
    pid, fd = pty.fork()
    if pid == 0:
        fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
        os.chdir(cwd)
        os.execv(sys.executable, [sys.executable, "-m", "hydraulic_vsc.cli", *args])
    return pid, fd


def finish(pid, fd, limit=120):
    """(exit status, what the terminal showed), reading the terminal so the command never blocks on it."""
    out, deadline = b"", time.monotonic() + limit
    while time.monotonic() < deadline:
        if select.select([fd], [], [], 0.1)[0]:
            try:
                out += os.read(fd, 65536)
            except OSError:   # the terminal closed: every process on it has ended
                pass
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            os.close(fd)
            return os.waitstatus_to_exitcode(status), out.decode(errors="replace")
    os.kill(pid, signal.SIGKILL)
    raise AssertionError(f"no exit within {limit} s: {out[-2000:]!r}")


def started(table, fd, limit=60):
    """Wait until the table has a finished run (it grows as the runs end)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if select.select([fd], [], [], 0.05)[0]:
            try:
                os.read(fd, 65536)
            except OSError:
                pass
        if table.is_file() and len(table.read_text().splitlines()) >= 3:
            return
    raise AssertionError("no run finished")


def check_table(out_dir):
    rows = sweep.read_table(out_dir / "table.csv")
    statuses = [r["status"] for r in rows]
    assert set(statuses) <= {"ok", "not run"} and "ok" in statuses and len(rows) < RUNS
    assert [r["run"] for r in rows] == sorted(r["run"] for r in rows)
    for r in rows:
        assert (out_dir / r["file"]).is_file() if r["status"] == "ok" else r["file"] is None
    assert not list((out_dir / "runs").glob(".*partial"))
    return rows


def interrupt(how, workers, tmp_path, fmu_dir):
    path = scenario_file(tmp_path)
    pid, fd = in_terminal(["sweep", str(path), "--build-dir", str(fmu_dir), "--workers", str(workers),
                           "--out-dir", "s", "--keep", "all"], tmp_path)
    started(tmp_path / "s" / "table.csv", fd)
    target, sig = how
    if target == "terminal":
        os.write(fd, b"\x03")   # the terminal's Ctrl-C: SIGINT to its foreground process group
    elif target == "main":
        os.kill(pid, sig)
    elif target == "group":
        os.killpg(os.getpgid(pid), sig)
    else:
        workers = [p for p in psutil.Process(pid).children() if "spawn_main" in " ".join(p.cmdline())]
        os.kill(workers[0].pid, sig)
    code, shown = finish(pid, fd)
    assert code == 130, shown
    assert "interrupted after" in shown and f"of {RUNS} runs" in shown and "Traceback" not in shown
    return path, check_table(tmp_path / "s")


WAYS = [("terminal", signal.SIGINT), ("main", signal.SIGINT), ("main", signal.SIGTERM), ("group", signal.SIGINT),
        ("group", signal.SIGTERM), ("worker", signal.SIGINT), ("worker", signal.SIGTERM)]


@pytest.mark.parametrize("how", WAYS[1:], ids=[f"{t}-{signal.Signals(s).name}" for t, s in WAYS[1:]])
def test_every_way_of_interrupting_a_sweep_keeps_its_table(how, tmp_path, fmu_dir):
    interrupt(how, 2, tmp_path, fmu_dir)


def test_ctrl_c_in_a_terminal_in_one_process(tmp_path, fmu_dir):
    """--workers 1: the run in progress is in this process, and stops after its exchange."""
    interrupt(WAYS[0], 1, tmp_path, fmu_dir)


def test_ctrl_c_in_a_terminal_then_resume_completes_the_table(tmp_path, fmu_dir):
    path, rows = interrupt(WAYS[0], 2, tmp_path, fmu_dir)
    kept = {r["run"]: (tmp_path / "s" / r["file"]).stat().st_mtime_ns for r in rows if r["status"] == "ok"}
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "sweep", str(path), "--build-dir",
                           str(fmu_dir), "--workers", "2", "--out-dir", "s", "--resume", "--keep", "all"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = sweep.read_table(tmp_path / "s" / "table.csv")
    assert [r["run"] for r in rows] == list(range(RUNS)) and {r["status"] for r in rows} == {"ok"}
    assert all((tmp_path / "s" / rows[int(i)]["file"]).stat().st_mtime_ns == t for i, t in kept.items())
