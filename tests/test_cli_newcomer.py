"""The command line as a new user meets it, through the real CLI in subprocesses: pipes closed early, corrupt
archives, output paths, messages and the conveniences of a mature tool."""
import os
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "hydraulic_vsc.cli"]


def cli(*args, cwd, **kwargs):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300, **kwargs)


def into_closed_pipe(args, cwd):
    """Run the CLI with stdout a pipe whose reader has already gone: every write to stdout fails (EPIPE),
    as it does when `head` has exited."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run([*CLI, *map(str, args)], stdout=write, stderr=subprocess.PIPE, text=True, cwd=cwd,
                              timeout=300)
    finally:
        os.close(write)


def test_every_command_ends_quietly_when_its_reader_goes(tmp_path, fmu_dir):
    plant = fmu_dir / "HydraulicActuator.fmu"
    short = ["--build-dir", fmu_dir, "--stop-time", "5.4"]
    assert cli("run", *short, "--out", "r.csv", cwd=tmp_path).returncode == 0
    for args in (["info", plant], ["validate", plant], ["run", *short, "--out", "p.csv"], ["plot", "r.csv"],
                 ["export-ssp", "--build-dir", fmu_dir, "--out", "s.ssp"],
                 ["sweep", "--build-dir", fmu_dir, "--vary", "stop_time=5.4", "--vary", "controller.K_sigma=1000,2000",
                  "--workers", "1"]):
        done = into_closed_pipe(args, tmp_path)   # stderr keeps what goes there (sweep's progress), no more
        assert done.returncode == 141 and "Error" not in done.stderr and "Traceback" not in done.stderr, args
    done = into_closed_pipe(["--help"], tmp_path)   # argparse drops its own write's error: status 0
    assert (done.returncode, done.stderr) == (0, "")
    assert (tmp_path / "p.csv").read_text().count("\n") == 1 + 1801   # header and rows: the file is whole


def test_a_real_pipe_into_head_is_quiet_every_time(tmp_path, fmu_dir):
    for _ in range(8):   # the reader exits before or after the writer's flush: both must be quiet
        done = subprocess.run(["bash", "-c", f"set -o pipefail; {' '.join(CLI)} info "
                               f"{fmu_dir / 'HydraulicActuator.fmu'} | head -1"],
                              capture_output=True, text=True, cwd=tmp_path, timeout=60)
        assert done.returncode in (0, 141) and done.stderr == ""
        assert done.stdout.startswith("HydraulicActuator (FMI 2.0")


@pytest.mark.parametrize("args, message", [
    (["run", "--out", "missing/x.csv"], "--out missing/x.csv: the folder missing does not exist"),
    (["run", "--plot", "missing/x.png"], "--plot missing/x.png: the folder missing does not exist"),
    (["run", "--metrics", "missing/m.json"], "--metrics missing/m.json: the folder missing does not exist"),
    (["run", "--metrics", "/proc/m.json"], "--metrics /proc/m.json: cannot write in /proc"),
    (["run", "--out", "."], "--out .: is a folder; give a file name"),
    (["sweep", "--out-dir", "a_file"], "--out-dir a_file: is a file, not a folder"),
    (["plot", "r.csv", "--out", "missing/f.png"], "--out missing/f.png: the folder missing does not exist"),
    (["report", "--out", "missing/R.md"], "--out missing/R.md: the folder missing does not exist"),
    (["export-ssp", "--out", "missing/s.ssp"], "--out missing/s.ssp: the folder missing does not exist"),
    (["build", "--out-dir", "a_file"], "--out-dir a_file: is a file, not a folder"),
    (["bench", "--build-dir", "a_file"], "--build-dir a_file: is a file, not a folder"),
])
def test_output_paths_are_refused_before_anything_runs(tmp_path, args, message):
    (tmp_path / "a_file").write_text("x")
    extra = [] if args[0] in ("plot", "build") or "--build-dir" in args else ["--build-dir", "fresh"]
    done = cli(*args, *extra, cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith(f"hydraulic-vsc: error: {message}") and done.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]   # nothing built, run or written


def test_version_and_a_help_that_opens_with_whole_sentences(tmp_path):
    from importlib.metadata import version
    done = cli("--version", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.startswith(f"hydraulic-vsc {version('hydraulic-vsc')} (Python ")
    text = cli("--help", cwd=tmp_path).stdout
    opening = " ".join(text.split("\n\n")[1].split())   # the paragraph after the usage
    assert opening.startswith("Variable-structure") and opening.endswith("2 bad input.")


def flipped(fmu, member, out):
    """A copy of `fmu` with one bit changed in the middle of `member`'s stored bytes."""
    import struct
    import zipfile
    info = zipfile.ZipFile(fmu).getinfo(member)
    data = bytearray(fmu.read_bytes())
    name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26:info.header_offset + 30])
    data[info.header_offset + 30 + name_len + extra_len + info.compress_size // 2] ^= 0x01
    out.write_bytes(data)
    return out


def test_a_corrupt_fmu_is_named_with_its_member_in_one_line(tmp_path, fmu_dir):
    from hydraulic_vsc.build import package_of
    member = f"resources/{package_of(fmu_dir / 'HydraulicActuator.fmu')}/fmu_src/HydraulicActuator.py"   # the wrapper
    flipped(fmu_dir / "HydraulicActuator.fmu", member, tmp_path / "flip.fmu")
    corrupt = f"flip.fmu is a corrupt archive: member {member} fails its CRC check"
    run = cli("run", "--plant", "flip.fmu", "--build-dir", fmu_dir, cwd=tmp_path)
    assert run.returncode == 2 and run.stderr.startswith(f"hydraulic-vsc: error: plant: {corrupt}")
    info = cli("info", "flip.fmu", cwd=tmp_path)
    assert (info.returncode, info.stdout) == (2, "") and info.stderr.startswith(f"hydraulic-vsc: error: {corrupt}")
    for done in (run, info):
        assert done.stderr.count("\n") == 1
    check = cli("validate", "flip.fmu", cwd=tmp_path)
    assert check.returncode == 1 and check.stderr == ""
    assert f"    - {corrupt} (changed since the archive was made)" in check.stdout.splitlines() and check.stdout.endswith("1 problem(s)\n")
    assert "fmpy validate: ok" not in check.stdout   # the checks that would read a damaged archive are not run


def test_an_archive_is_checked_once_per_content(tmp_path, fmu_dir, monkeypatch):
    import shutil
    import zipfile
    from hydraulic_vsc.master import CosimError, unzip
    good = shutil.copy(fmu_dir / "SignalSource.fmu", tmp_path / "a.fmu")
    unzip.check_archive(good, "FMU")
    monkeypatch.setattr(zipfile.ZipFile, "open", lambda *a, **k: pytest.fail("read again"))
    unzip.check_archive(good, "FMU")   # the same bytes: no member is read again
    monkeypatch.undo()
    flipped(fmu_dir / "SignalSource.fmu", "modelDescription.xml", tmp_path / "a.fmu")
    with pytest.raises(CosimError, match="member modelDescription.xml"):   # new bytes are checked
        unzip.check_archive(good, "FMU")


def test_validate_names_a_folder_and_an_empty_file_without_run_failed(tmp_path):
    (tmp_path / "D.fmu").mkdir()
    (tmp_path / "empty.fmu").write_bytes(b"")
    folder = cli("validate", "D.fmu", cwd=tmp_path)
    assert folder.returncode == 2 and folder.stderr.startswith("hydraulic-vsc: error: D.fmu is a folder, not an FMU")
    empty = cli("validate", "empty.fmu", cwd=tmp_path)
    assert empty.returncode == 1 and empty.stderr == "" and "empty.fmu is not a readable FMU" in empty.stdout


def test_results_are_a_mapping_of_columns(tmp_path):
    import numpy as np
    from hydraulic_vsc import api
    (tmp_path / "r.csv").write_text("time,plant.F,controller.u\n0,1,5\n0.003,2,6\n0.006,4,7\n")
    res = api.read_csv(tmp_path / "r.csv")
    assert list(res) == list(res.keys()) == ["time", "plant.F", "controller.u"] and len(res) == 3
    assert "plant.F" in res and "plant.x" not in res and res.get("plant.x") is None
    assert [(name, list(y)) for name, y in res.items()][1] == ("plant.F", [1.0, 2.0, 4.0])
    assert dict(res)["controller.u"][-1] == 7.0 and np.array_equal(res["time"], [0, 0.003, 0.006])


def test_sweep_settings_summary_used_folder_and_resume_counts(tmp_path, fmu_dir):
    from hydraulic_vsc import store, sweep
    base = ["sweep", "--build-dir", fmu_dir, "--out-dir", "s", "--workers", "1", "--stop-time", "5.4",
            "--step", "0.006", "--set", "plant.valve_dynamics=false"]
    done = cli(*base, "--vary", "controller.K_sigma=2000,4000", "--plot", "s.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = sweep.read_table(tmp_path / "s" / "table.csv")
    assert sweep.axes_of(rows) == ["controller.K_sigma"]   # the settings are not axes: no legend carries them
    res = store.read_results(tmp_path / "s" / rows[0]["file"])
    assert res["time"][-1] == pytest.approx(5.4) and res["time"][1] == pytest.approx(0.006)
    lines = done.stdout.splitlines()
    assert lines[0] == "2 runs: 2 ok" and lines[-2:] == ["table in s/table.csv", "wrote s.png"]
    overshoot = next(line for line in lines if line.startswith("overshoot_pct")).split()
    values = [r["overshoot_pct"] for r in rows]
    assert [float(overshoot[1]), float(overshoot[2])] == pytest.approx([min(values), max(values)], rel=1e-3)
    assert overshoot[3:6] == [str(sum(v < 10 for v in values)), "of", "2"]
    again = cli(*base, "--vary", "controller.K_sigma=2000,4000", cwd=tmp_path)
    assert again.returncode == 2 and again.stderr.startswith("hydraulic-vsc: error: --out-dir s holds an earlier "
                                                             "sweep (table.csv, ") and again.stderr.endswith(
        "): give --resume to go on with it, --overwrite to replace it, or another --out-dir\n")
    resumed = cli(*base, "--vary", "controller.K_sigma=2000,4000,8000", "--resume", cwd=tmp_path)
    assert resumed.returncode == 0 and "resumed: ran 1, kept 2 done before" in resumed.stdout.splitlines()
    replaced = cli(*base, "--vary", "controller.K_sigma=3000", "--overwrite", cwd=tmp_path)
    assert replaced.stdout.startswith("removed the earlier sweep in s (table.csv, ")
    assert replaced.stdout.splitlines()[1] == "1 run: 1 ok"
    assert [r["controller.K_sigma"] for r in sweep.read_table(tmp_path / "s" / "table.csv")] == [3000]


def in_a_terminal(args, cwd, columns=100):
    """(exit status, what a terminal of `columns` columns showed) of the CLI run in a pseudo-terminal."""
    import fcntl
    import pty
    import struct
    import termios
    pid, fd = pty.fork()
    if pid == 0:   # the child: the CLI, with the terminal as stdin, stdout and stderr
        os.chdir(cwd)
        os.execv(sys.executable, [*CLI, *map(str, args)])
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    shown = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:   # the child has closed the terminal
            break
        if not chunk:
            break
        shown += chunk
    _, status = os.waitpid(pid, 0)
    os.close(fd)
    return os.waitstatus_to_exitcode(status), shown.decode(errors="replace")


def test_the_first_run_says_it_builds_with_a_bar_on_a_terminal_only(tmp_path):
    import re
    import time
    (tmp_path / "s.json").write_text('{"fmus": {"source": "SignalSource"}, "step": 0.01, "stop_time": 0.2}')
    logged = cli("run", "s.json", "--build-dir", "a", "--out", "a.csv", cwd=tmp_path)
    assert logged.returncode == 0 and logged.stderr == "hydraulic-vsc: building SignalSource into a (once, until " \
                                                       "their sources change)\n"   # a log gets no bar
    started = time.perf_counter()
    status, shown = in_a_terminal(["run", "s.json", "--build-dir", "b", "--out", "b.csv"], tmp_path)
    elapsed = time.perf_counter() - started
    assert status == 0 and "hydraulic-vsc: building SignalSource into b" in shown
    assert re.search(r"building: +100%.*\| 1/1 \[\d\d:\d\d<00:00, +[\d.]+(s/FMU|FMU/s)[],]", shown), shown
    wall = float(re.search(r"; ([\d.]+) s wall", shown)[1])
    assert wall < 0.5 * elapsed   # the build (most of the process's time) is not the run's
    again = cli("run", "s.json", "--build-dir", "b", "--out", "b.csv", cwd=tmp_path)
    assert again.stderr == ""   # built once


@pytest.mark.parametrize("args, hint", [
    (["run", "--set", "plant.bta=7e8"], "plant (HydraulicActuator.fmu) has no variable 'bta'; did you mean plant.beta?"),
    (["sweep", "--vary", "controller.K_sigm=1000,2000"], "no variable 'K_sigm'; did you mean controller.K_sigma?"),
    (["sweep", "--vary", "stoptime=4"], "did you mean stop_time?"),
    (["run", "--plant", "PLANT", "--map", "plant.x_sp=xsp"], "no variable 'xsp' (name map x_sp -> xsp); did you mean x_sp?"),
    (["run", "typo.json"], "scenario typo.json: unknown key(s) paramters; did you mean parameters?"),
    (["run", "baselin"], "scenario not found: baselin; did you mean baseline? (shipped: baseline,"),
])
def test_a_misspelt_name_gets_did_you_mean(tmp_path, fmu_dir, args, hint):
    (tmp_path / "typo.json").write_text('{"base": "baseline", "paramters": {"plant.beta": 7e8}}')
    args = [str(fmu_dir / "HydraulicActuator.fmu") if a == "PLANT" else a for a in args]
    done = cli(*args, "--build-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 2 and hint in done.stderr and done.stderr.count("\n") == 1, done.stderr


def test_info_has_column_headers_and_marks_the_tunable_parameters(tmp_path, fmu_dir):
    done = cli("info", fmu_dir / "HydraulicActuator.fmu", cwd=tmp_path)
    lines = done.stdout.splitlines()
    header = lines[lines.index("parameters:") + 1].split()
    assert header == ["name", "type", "unit", "variability", "start", "range", "description"]
    rows = {line.split()[0]: line.split() for line in lines[lines.index("parameters:") + 2:] if line.startswith("  ")}
    assert rows["tau"][1:4] == ["Real", "s", "tunable"] and rows["k_sp"][3] == "fixed"   # as README's list
    assert rows["valve_stuck"][1:3] == ["Boolean", "tunable"]   # no unit: the columns still line up
    assert lines[lines.index("parameters:") + 1].index("variability") == lines[
        next(i for i, line in enumerate(lines) if line.startswith("  tau "))].index("tunable")


UNCONNECTED = ('{"base": "baseline", "connections": [["plant.F", "controller.F"], ["plant.p_i", "controller.p_i"], '
               '["plant.p_o", "controller.p_o"], ["controller.u", "plant.u"]]}')   # controller.v left out
WARNING = ("hydraulic-vsc: warning: controller.v is connected to nothing (no connection, signal, table or --set): "
           "it keeps its start value, 0 m/s, throughout\n")


def test_an_unconnected_input_is_warned_about_once(tmp_path, fmu_dir):
    (tmp_path / "u.json").write_text(UNCONNECTED)
    short = ["--build-dir", fmu_dir, "--stop-time", "5.1"]
    run = cli("run", "u.json", *short, cwd=tmp_path)
    assert run.returncode == 0 and run.stderr == WARNING
    assert cli("run", "u.json", *short, "--set", "controller.v=0", cwd=tmp_path).stderr == ""   # set: meant
    swept = cli("sweep", "u.json", *short, "--vary", "controller.K_sigma=1000,2000", "--workers", "1", cwd=tmp_path)
    assert swept.returncode == 0 and swept.stderr.count("warning") == 1 and WARNING in swept.stderr   # not per run


def test_an_input_documented_as_meant_unconnected_is_not_warned_about(fmu_dir):
    from hydraulic_vsc import api
    sc = api.load_scenario()
    sc.connections = [c for c in sc.connections if c[1] != "controller.v"]
    system = api.system_of(sc, api.resolve_fmus(sc, None, fmu_dir))
    [(name, start, unit)] = system.unconnected()
    assert (name, float(start), unit) == ("controller.v", 0.0, "m/s")
    system.fmus["controller"].variables["v"].description = "measured piston velocity (0 when unconnected)"
    assert system.unconnected() == []


def test_plot_of_an_empty_file_and_a_c_build_into_no_folder_are_one_line(tmp_path):
    from hydraulic_vsc import yardstick
    from hydraulic_vsc.master import CosimError
    (tmp_path / "empty.csv").write_text("")
    done = cli("plot", "empty.csv", cwd=tmp_path)
    assert done.returncode == 2 and done.stderr == ("hydraulic-vsc: error: empty.csv is not a result file of this "
                                                    "tool (time, then INSTANCE.VARIABLE columns)\n")   # no warning
    with pytest.raises(CosimError, match="cannot build HydraulicPlantC.fmu into .*missing: no such folder"):
        yardstick.build("HydraulicPlantC", tmp_path / "missing")
    (tmp_path / "Bad.c").write_text("int f( {")
    with pytest.raises(CosimError, match=r"gcc could not compile .*Bad\.c: .*error"):
        yardstick.build("Bad", tmp_path, sources=tmp_path)


def test_a_sweeps_progress_bar_is_drawn_on_a_terminal_only(tmp_path, fmu_dir):
    """A log (stderr a pipe or a file) gets the sweep's own lines, not a bar's redraws; a terminal gets the bar."""
    from test_interrupt import finish, in_terminal
    args = ["sweep", "--build-dir", str(fmu_dir), "--vary", "stop_time=5.4", "--vary",
            "controller.K_sigma=1000,2000", "--workers", "1"]
    logged = cli(*args, "--out-dir", "logged", cwd=tmp_path)
    assert logged.returncode == 0, logged.stderr
    assert "run/s" not in logged.stderr and "\r" not in logged.stderr
    assert "2 runs: 2 ok" in logged.stdout + logged.stderr
    status, shown = finish(*in_terminal([*args, "--out-dir", "shown"], tmp_path))
    assert status == 0 and "run/s" in shown, shown[-2000:]
