"""Paths that are not regular files: a device that never ends (/dev/zero), a FIFO nobody writes to. Every
command that reads a path refuses them in one line, fast, instead of hanging or eating memory."""
import json
import os
import subprocess
import sys

import pytest

SPECIAL = ["/dev/zero", "FIFO"]


def special(tmp_path, kind):
    if kind == "FIFO":
        path = tmp_path / "pipe"
        os.mkfifo(path)
        return str(path)
    return kind


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=60)   # a hang fails the test


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.parametrize("kind", SPECIAL)
@pytest.mark.parametrize("command", ["plant", "scenario", "ssp", "table", "plot", "validate", "info"])
def test_a_path_that_is_not_a_file_is_refused(tmp_path, fmu_dir, kind, command):
    path = special(tmp_path, kind)
    if command == "table":
        (tmp_path / "s.json").write_text(json.dumps({"base": "baseline", "signals": {
            "controller.F_d": {"type": "table", "file": path}}}))
    args = {"plant": ["run", "--plant", path], "scenario": ["run", path], "ssp": None,
            "table": ["run", "s.json"], "plot": ["plot", path], "validate": ["validate", path],
            "info": ["info", path]}[command]
    if command == "ssp":   # a name ending in .ssp, the same kind of file
        link = tmp_path / "system.ssp"
        os.symlink(path, link)
        args = ["run", str(link)]
    done = cli(*args, "--build-dir", str(fmu_dir), cwd=tmp_path) if command in ("plant", "scenario", "ssp", "table") \
        else cli(*args, cwd=tmp_path)
    assert done.returncode in (1, 2), done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
