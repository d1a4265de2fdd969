"""Sweeps on Dask clusters whose workers share nothing with the client: the same table and run files as a
local sweep, bit for bit, through a killed and an added worker; a crashing FMU fails its run only; a
stopped client's table is completed by --resume; each error in one line; TLS."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import dask
import pytest

from hydraulic_vsc import api, build, store, sweep
from hydraulic_vsc.master import CosimError, Interrupted, request_stop

distributed = pytest.importorskip("distributed")
from hydraulic_vsc.sweep import remote   # noqa: E402 (needs distributed)

HERE = Path(__file__).parent
ALL = store.Keep(store.ALL, "csv")   # every run's columns, as CSV: compared byte for byte


def scenario_file(folder, runs, stop_time=1.0):
    """The paper's loop with its reference force from a table file beside the scenario (a file it names)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "force.csv").write_text("time,value\n0,0\n0.1,0\n0.1,1000\n10,1000\n")
    sc = json.loads((api.load_scenario().folder / "baseline.json").read_text())
    sc.update(signals={"controller.F_d": {"type": "table", "file": "force.csv"}},
              parameters={"plant.valve_dynamics": False}, stop_time=stop_time,
              sweep={"controller.K_sigma": [1000 + 50 * k for k in range(runs)]})
    path = folder / "rig.json"
    path.write_text(json.dumps(sc))
    return path


def same_files(a, b):
    """The two sweep folders hold the same table and run files, byte for byte."""
    names = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for name in names:
        if name.suffix == ".parquet":   # the same table, cell for cell
            import pyarrow.parquet as pq
            assert pq.read_table(a / name).equals(pq.read_table(b / name)), name
        else:
            assert (a / name).read_bytes() == (b / name).read_bytes(), name


def private_worker(address, folder, hidden):
    """A Dask worker process (no nanny: its pid is the worker) that cannot see the client's files: in a
    private mount namespace where the folder `hidden` (the tests' temporary root, with every FMU, scenario
    and sweep folder of the client) is an empty tmpfs, where the machine allows it (root), else at least in a
    folder of its own; started outside any checkout. Only `hidden` is covered, not all of /tmp: the project
    and the interpreter the worker runs (a CI's virtual environment, an editable checkout) may live in /tmp."""
    command = [sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny", "--nthreads", "1",
               "--local-directory", str(folder)]
    if os.geteuid() == 0 and shutil.which("unshare"):
        command = ["unshare", "-m", "--propagation", "private", "sh", "-c",
                   'mount -t tmpfs none "$0" && exec "$@"', str(hidden), *command]
    Path(folder).mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(command, cwd="/", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wait_for_workers(client, n, limit=60):
    deadline = time.monotonic() + limit
    while len(client.scheduler_info(n_workers=-1)["workers"]) < n:
        assert time.monotonic() < deadline, f"fewer than {n} workers joined"
        time.sleep(0.1)


def test_workers_that_share_nothing_give_the_local_sweep_through_a_killed_and_an_added_worker(tmp_path, fmu_dir,
                                                                                              tmp_path_factory):
    runs = 16
    hidden = tmp_path_factory.getbasetemp()
    outside = Path(tempfile.mkdtemp(prefix="dask-workers-"))   # the workers' own folders, beside what is hidden
    local = tmp_path / "local"
    sweep.run(scenario_file(tmp_path / "ref", runs), out_dir=local, build_dir=fmu_dir, workers=2, keep=ALL)
    # the client's own copies, removed once it has read them: no worker can find them
    source = tmp_path / "client"
    path = scenario_file(source, runs)
    shutil.copytree(fmu_dir, source / "build")
    scheduler = distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None)
    workers = [private_worker(scheduler.scheduler_address, outside / "w1", hidden)]
    try:
        with distributed.Client(scheduler.scheduler_address) as client:
            wait_for_workers(client, 1)

            def progress(done, total, row):
                if done == 1:
                    shutil.rmtree(source)
                if done == 3:   # a worker joins, then the first one is killed in the middle of a run
                    workers.append(private_worker(scheduler.scheduler_address, outside / "w2", hidden))
                    wait_for_workers(client, 2)
                    os.kill(workers[0].pid, signal.SIGKILL)
            rows, table = sweep.run(str(path), out_dir=tmp_path / "dask", build_dir=source / "build", dask=client,
                                    progress=progress, keep=ALL)
        assert workers[0].wait(10) == -signal.SIGKILL and workers[1].poll() is None
    finally:
        for w in workers:
            w.kill()
            w.wait()
        scheduler.close()
        shutil.rmtree(outside, ignore_errors=True)
    assert [r["status"] for r in rows] == ["ok"] * runs
    same_files(local, tmp_path / "dask")


def test_a_stopped_client_then_resume_and_a_crashing_fmu(tmp_path, fmu_dir):
    """Stop requested on the client (its Ctrl-C) after two runs: the table has them, the others are not run
    or absent, and --resume completes it as the local sweep has it. Then an FMU that kills its worker
    process fails that run only, without being retried for ever."""
    from hydraulic_vsc import yardstick
    local = tmp_path / "local"
    path = scenario_file(tmp_path / "sc", 8, stop_time=0.5)
    sweep.run(str(path), out_dir=local, build_dir=fmu_dir, workers=2, keep=ALL)
    (tmp_path / "faulty").mkdir()
    faulty = yardstick.build("Faulty", tmp_path / "faulty", HERE / "fmus_c")
    crash = tmp_path / "crash.json"
    crash.write_text(json.dumps({"fmus": {"f": str(faulty)}, "parameters": {"f.fail_at": 0.05}, "step": 0.01,
                                 "stop_time": 0.2, "sweep": {"f.mode": [0, 4, 0]}}))
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):   # one retry, then it has failed
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        def stop(done, total, row):
            if done == 2:
                request_stop()
        with pytest.raises(Interrupted, match="interrupted after"):
            sweep.run(str(path), out_dir=tmp_path / "dask", build_dir=fmu_dir, dask=client, progress=stop, keep=ALL)
        statuses = [r["status"] for r in sweep.read_table(tmp_path / "dask" / "table.csv")]
        assert statuses.count("ok") >= 2 and set(statuses) <= {"ok", "not run"} and len(statuses) < 8 + 1
        sweep.run(str(path), out_dir=tmp_path / "dask", build_dir=fmu_dir, dask=client, resume=True, keep=ALL)
        same_files(local, tmp_path / "dask")
        # with --isolate the crash kills the FMU's own process on the worker: that run fails, the others not
        rows, _ = sweep.run(str(crash), out_dir=tmp_path / "isolated", dask=client, isolate=True)
        assert [r["status"] for r in rows] == ["ok", "failed", "ok"] and "SIGSEGV" in rows[1]["error"]
        # without it the worker dies: retried once, then made again with --isolate, which fails it alone. Dask
        # counts the death against every run the worker held, queued ones too: those are made again and end ok
        rows, _ = sweep.run(str(crash), out_dir=tmp_path / "crash", dask=client)
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"] and "SIGSEGV" in rows[1]["error"]


def test_a_batch_whose_worker_dies_has_its_runs_made_again_isolated_and_only_the_crashing_one_fails(tmp_path,
                                                                                                  monkeypatch):
    """Short runs go several to a task; the batch holding the run that segfaults its worker fails on Dask (retried
    once here, then KilledWorker), and its runs are made again one a task, each FMU in a process of its own: that
    run fails with its signal, its batch's others and every other run end ok."""
    from hydraulic_vsc import yardstick
    (tmp_path / "faulty").mkdir()
    faulty = yardstick.build("Faulty", tmp_path / "faulty", HERE / "fmus_c")
    crash = tmp_path / "crash.json"
    modes = [0] * 60 + [4] + [0] * 20
    crash.write_text(json.dumps({"fmus": {"f": str(faulty)}, "parameters": {"f.fail_at": 0.05}, "step": 0.01,
                                 "stop_time": 0.2, "sweep": {"f.mode": modes}}))
    sent = []
    dispatch = remote.Dask._dispatch
    monkeypatch.setattr(remote.Dask, "_dispatch", lambda self, tasks: sent.append(
        [(t[0], t[6]["isolate"]) for t in tasks]) or dispatch(self, tasks))
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        rows, _ = sweep.run(str(crash), out_dir=tmp_path / "crash", dask=client)
    crasher = modes.index(4)
    held = [batch for batch in sent if (crasher, False) in batch]
    assert len(held) == 1 and len(held[0]) > 1   # in a batch
    assert all([(i, True)] in sent for i, _ in held[0])   # then each of its runs alone, isolated
    assert rows[crasher]["status"] == "failed" and "SIGSEGV" in rows[crasher]["error"]
    assert [r["status"] for i, r in enumerate(rows) if i != crasher] == ["ok"] * (len(modes) - 1)


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_each_cluster_error_is_one_line(tmp_path, fmu_dir):
    path = scenario_file(tmp_path, 2, stop_time=0.3)
    common = ["sweep", str(path), "--build-dir", str(fmu_dir), "--dask-wait", "1"]
    unreachable = cli(*common, "--dask", "tcp://127.0.0.1:9", cwd=tmp_path)
    assert unreachable.returncode == 2 and unreachable.stderr.startswith(
        "hydraulic-vsc: error: cannot reach the Dask scheduler at tcp://127.0.0.1:9")
    assert len(unreachable.stderr.splitlines()) == 1
    with distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None) as empty:
        none = cli(*common, "--dask", empty.scheduler_address, cwd=tmp_path)
    assert none.returncode == 2 and none.stderr == \
        f"hydraulic-vsc: error: no Dask worker joined the scheduler at {empty.scheduler_address} within 1 s\n"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        client.run(lambda: setattr(remote, "VERSION", "0.0.1"))
        with pytest.raises(CosimError, match=r"^Dask worker tcp://\S+ has hydraulic-vsc 0.0.1, the client "
                                             rf"{remote.VERSION}: install the client's version on every worker$"):
            sweep.run(str(path), out_dir=tmp_path / "v", build_dir=fmu_dir, dask=client)
        client.run(lambda: setattr(remote, "VERSION", remote.importlib.metadata.version("hydraulic-vsc")))
        client.run(lambda: setattr(remote, "ABI", "cpython-39-x86_64-linux-gnu"))
        if build.kernel_of(fmu_dir / "HydraulicActuator.fmu").startswith("compiled"):
            with pytest.raises(CosimError, match="runs cpython-39-x86_64-linux-gnu, and the plant FMU's kernel is "
                                                 "compiled"):
                sweep.run(str(path), out_dir=tmp_path / "k", build_dir=fmu_dir, dask=client)
    assert not any((tmp_path / "v" / "runs").iterdir())


def test_plain_tcp_off_loopback_is_warned_about():
    assert "anyone who can reach the scheduler can run code on its workers" in remote.insecure("tcp://192.0.2.7:8786")
    assert "plain TCP" in remote.insecure("192.0.2.7:8786")
    assert remote.insecure("tcp://127.0.0.1:8786") == remote.insecure("tcp://localhost:8786") == ""
    assert remote.insecure("tls://192.0.2.7:8786") == ""


def certificate(folder):
    """A self-signed certificate (its own CA) and key for the scheduler, the workers and the client."""
    key, cert = folder / "key.pem", folder / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
                    "/CN=hvsc-test", "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", str(key), "-out",
                    str(cert)], check=True, capture_output=True)
    return cert, key


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make a certificate")
def test_a_sweep_over_tls(tmp_path, fmu_dir):
    from distributed.security import Security
    cert, key = certificate(tmp_path)
    security = Security(tls_ca_file=str(cert), tls_scheduler_cert=str(cert), tls_scheduler_key=str(key),
                        tls_worker_cert=str(cert), tls_worker_key=str(key), tls_client_cert=str(cert),
                        tls_client_key=str(key), require_encryption=True)
    path = scenario_file(tmp_path, 2, stop_time=0.3)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", protocol="tls://",
                                  security=security, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        done = cli("sweep", str(path), "--build-dir", str(fmu_dir), "--dask", address, "--tls-ca-file", str(cert),
                   "--tls-cert", str(cert), "--tls-key", str(key), "--out-dir", "s", cwd=tmp_path)
        plain = cli("sweep", str(path), "--build-dir", str(fmu_dir), "--dask", address, "--dask-wait", "2",
                    "--out-dir", "p", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert [r["status"] for r in sweep.read_table(tmp_path / "s" / "table.csv")] == ["ok", "ok"]
    assert plain.returncode == 2 and "cannot reach the Dask scheduler" in plain.stderr
