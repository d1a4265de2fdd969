"""Sweeps on a Dask cluster whose workers share nothing with this machine but the network.

A worker needs only this project installed, in the client's version. Everything else travels:
- each FMU by its content, once per worker: a task of its bytes keyed on their SHA-256, which Dask keeps
  on the workers that have it and copies to one that needs it; the worker keeps the file under its digest
  in its own folder and checks the bytes against the digest before it writes or loads them;
- the scenario, with every file it names (signal and input tables), the same way;
- the runs' rows and columns back to the client (compressed when that pays), which writes runs/ and the
  table (table.ResultWriter), so --resume needs only the client's disk.
A worker lost mid-sweep has its runs done by the others (Dask reschedules them); a task whose FMU kills the
worker process is retried by Dask up to distributed.scheduler.allowed-failures times (3 by default), then
its runs are made again with each FMU in a process of its own (see Dask), and the sweep goes on.

Dask runs whatever is pickled to it: a scheduler reachable by others must use TLS (tls://, with
distributed's Security), see connect().
"""
import dataclasses
import hashlib
import importlib.metadata
import ipaddress
import itertools
import os
import pickle
import socket
import sysconfig
import time
import zlib
from concurrent.futures import CancelledError, Future
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np

from .. import build as builder
from ..master import CosimError, Results
from . import batches
from .table import failed, not_run
from .task import digest, run_point

VERSION = importlib.metadata.version("hydraulic-vsc")
ABI = sysconfig.get_config_var("EXT_SUFFIX").strip(".").rsplit(".", 1)[0]   # cpython-311-x86_64-linux-gnu
ISOLATED_TRIES = 3   # a run made isolated whose worker still dies under it (of another task's run) is sent again
FETCH_S = 0.5    # the first try to fetch a finished batch's results [s]; each next one twice as long, up to 10


def identity():
    """What a worker must share with the client: the project's version, and the ABI its Python loads
    compiled extension modules for (the plant FMU's compiled kernel is built for one)."""
    return {"version": VERSION, "abi": ABI}


def mismatch(worker, client, kernels):
    """Why a worker of identity `worker` cannot run the client's sweep, or "": another project version, or a
    compiled plant kernel (kernels: the FMUs' kernel descriptions) its Python would not load."""
    if worker["version"] != client["version"]:
        return f"has hydraulic-vsc {worker['version']}, the client {client['version']}"
    compiled = [k for k in kernels if k.startswith("compiled") and worker["abi"] not in k]
    if compiled:
        return f"runs {worker['abi']}, and the plant FMU's kernel is {compiled[0]}: it would run another kernel"
    return ""


def insecure(address):
    """A warning for a plain tcp:// scheduler address that is not on loopback, else ""."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp":
        return ""
    host = parts.hostname or ""
    try:
        loopback = all(ipaddress.ip_address(info[4][0]).is_loopback
                       for info in socket.getaddrinfo(host, None)) if host else False
    except (OSError, ValueError):
        loopback = False
    if loopback:
        return ""
    return (f"{address} is plain TCP off this machine: anyone who can reach the scheduler can run code on its "
            f"workers and read the sweep; use tls:// with certificates (README, Dask clusters)")


def connect(address, timeout=10, wait=60, security=None, warn=print):
    """A distributed.Client of the scheduler at `address` with at least one worker; CosimError (one line) if
    the scheduler cannot be reached in `timeout` s or no worker joins it in `wait` s."""
    try:
        from distributed import Client
    except ImportError:
        raise CosimError("--dask needs dask's distributed package: pip install 'hydraulic-vsc[dask]'") from None
    why = insecure(address)
    if why:
        warn(f"hydraulic-vsc: warning: {why}")
    try:
        client = Client(address, timeout=timeout, security=security)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        raise CosimError(f"cannot reach the Dask scheduler at {address}: {' '.join(str(e).split())}") from None
    try:
        client.wait_for_workers(1, timeout=wait)
    except (TimeoutError, OSError):
        client.close()
        raise CosimError(f"no Dask worker joined the scheduler at {address} within {wait:g} s") from None
    return client


class Dask(batches.Batches):
    """The execution backend (execution.drive) of a distributed.Client. Short runs go in batches, as to the
    local pool (batches.py): a task's cost to the client and the scheduler is paid once a batch. A task whose
    worker process dies (an FMU that crashes it) is retried by Dask, and once it has failed its runs are made
    again one a task, each FMU in a process of its own on the worker (api.run's isolate, which gives the same
    numbers): the run that crashes fails with what killed its FMU, the others end as they would have, and no
    worker dies of them again. Dask counts a death against every task the worker held, queued ones too: a run
    is recorded failed with its worker only after ISOLATED_TRIES tries so.

    A finished batch's results are fetched in the sweep's thread, each fetch within a time that doubles at
    each try: a fetch can wait for a lost worker's results to be made again, and Dask's callback thread, which
    tells every future's end, cancellations too, must not wait on it."""
    batch_s = 0.5   # a task costs the client 2-4 ms of CPU, several times the local pool's 0.7 ms: larger batches

    def __init__(self, client, sc, fmus):
        self.client = client
        self.me = identity()
        self.kernels = sorted({builder.kernel_of(p) for p in fmus.values()})
        for worker, theirs in client.run(identity).items():
            why = mismatch(theirs, self.me, self.kernels)
            if why:
                raise CosimError(f"Dask worker {worker} {why}: install the client's version on every worker")
        self.instances = list(fmus)
        self.shared = [self._shared("fmu", Path(fmus[name]).read_bytes()) for name in self.instances]
        self.shared.append(self._shared("scenario", pickle.dumps(bundle(sc))))
        self.token = hashlib.sha256(os.urandom(16)).hexdigest()[:12]
        self.batch_number = itertools.count()   # in each batch's key
        self.isolated = {}   # a run's index -> the times it was sent isolated
        self.fetching = []   # [a finished batch's future, its runs, the tries to fetch its results]
        self.wake = Future()
        super().__init__(self._workers())
        self.checked = time.monotonic()

    def _shared(self, kind, data):
        """A future of `data` on the cluster, keyed on its digest: sent to each worker once."""
        key = hashlib.sha256(data).hexdigest()
        return key, self.client.submit(_hold, data, key=f"hvsc-{kind}-{key}", pure=False)

    def _workers(self):
        return max(2, sum(self.client.nthreads().values()))

    def _dispatch(self, tasks):
        runs = [(index, parameters, point, window, isolation, reuse, keep)
                for index, _, parameters, point, _, window, isolation, reuse, keep in tasks]
        context = self.instances, [k for k, _ in self.shared], self.me, self.kernels, 2 * self.batch_s
        return self.client.submit(remote_batch, runs, context, *[f for _, f in self.shared],
                                  key=f"hvsc-runs-{self.token}-{next(self.batch_number)}", pure=False)

    def _back(self, sent, batch):
        if sent.status == "finished":   # fetched in wait, which this wakes
            self.fetching.append([sent, batch, 0])
            self.sent.discard(sent)
            wake = self.wake
            if not wake.done():
                wake.set_result(None)
        else:
            super()._back(sent, batch)

    def _fetch(self):
        for item in list(self.fetching):
            sent, batch, tries = item
            try:
                outcomes = sent.result(timeout=min(FETCH_S * 2 ** tries, 10.0))
            except TimeoutError:
                item[2] += 1
                return   # the others at the next wait: one wait at most holds the sweep's loop
            except BaseException as e:
                self.fetching.remove(item)
                self._failed(batch, e)
                continue
            self.fetching.remove(item)
            self._deliver(batch, outcomes)

    def _failed(self, batch, error):
        from distributed import KilledWorker
        for task, f in batch:
            if self.stopped:
                batches.cancel(f)
            elif isinstance(error, KilledWorker) and self.isolated.get(task[0], 0) < ISOLATED_TRIES:
                self.again.append((task, f))
            elif isinstance(error, KilledWorker):
                why = f"the Dask worker process running it died each time it was tried ({error})"
                batches.resolve(f, (failed(task, why), None))
            else:
                batches.resolve(f, error=error)

    def _lost(self, batch):
        if self.stopped:
            return super()._lost(batch)
        for task, f in batch:   # cancelled by no one here: the client lost its scheduler
            batches.resolve(f, (not_run(task[0], "lost with the Dask scheduler (cancelled)"), None))

    def wait(self, futures, timeout):
        if time.monotonic() - self.checked > 2:   # workers come and go: keep them all busy
            self.workers, self.checked = self._workers(), time.monotonic()
        self.wake = Future()   # before the fetch: a batch finished after it wakes this wait
        if self.stopped:   # what waits to be fetched is not run, as what waits to be made again (Batches.wait)
            while self.fetching:
                sent, batch, _ = self.fetching.pop()
                self._lost(batch)
                self.client.cancel([sent])
        else:
            self._fetch()
            while self.again:
                task, future = self.again.pop(0)
                self.isolated[task[0]] = self.isolated.get(task[0], 0) + 1
                self._post([(isolated(task), future)])
        return super().wait([*futures, self.wake], timeout) - {self.wake}

    def outcome(self, future, index):
        if future.cancelled():
            return not_run(index), None
        try:
            row, packed = future.result()
        except (CancelledError, OSError) as e:   # the scheduler was lost: the sweep stops, --resume goes on
            return not_run(index, f"lost with the Dask scheduler ({type(e).__name__})"), None
        return row, unpack(packed)

    def _abort(self, sent):
        self.client.cancel(sent)

    def kill(self):
        pass

    def close(self):
        self.client.cancel([f for _, f in self.shared] + list(self.sent) + [item[0] for item in self.fetching])


def isolated(task):
    """The sweep task with each FMU in a process of its own (api.run's isolate), its instances made anew."""
    index, sc, parameters, point, fmus, window, isolation, reuse, keep = task
    return index, sc, parameters, point, fmus, window, {**isolation, "isolate": True}, frozenset(), keep


def _hold(data):
    return data


def bundle(sc):
    """(the scenario with every file it names renamed to a file carried with it, {name: bytes})."""
    files = {}

    def carried(name):
        path = Path(sc.folder) / name
        try:
            data = path.read_bytes()
        except OSError as e:
            raise CosimError(f"cannot read {path}: {e.strerror}") from None
        carry = f"{hashlib.sha256(data).hexdigest()[:16]}-{path.name}"
        files[carry] = data
        return carry
    signals = {dest: {**spec, "file": carried(spec["file"])} if isinstance(spec, dict) and spec.get("file") else spec
               for dest, spec in sc.signals.items()}
    inputs = {instance: carried(table) for instance, table in sc.inputs.items()}
    return dataclasses.replace(sc, signals=signals, inputs=inputs, folder=Path(".")), files


def pack(results):
    """A run's columns, each in its own dtype (Int64 columns stay exact), as one block of bytes,
    zlib-compressed when that saves a fifth or more; the rest of its Results (complete, error, units, ...)
    as they are."""
    if results is None:
        return None
    arrays = [np.ascontiguousarray(results.time), *(np.ascontiguousarray(c) for c in results.columns.values())]
    raw = b"".join(a.tobytes() for a in arrays)
    small = zlib.compress(raw, 1)
    compressed = len(small) < 0.8 * len(raw)
    rest = {f.name: getattr(results, f.name) for f in dataclasses.fields(results) if f.name not in ("time", "columns")}
    return (list(results.columns), [a.dtype.str for a in arrays], len(results.time), small if compressed else raw,
            compressed, rest)


def unpack(packed):
    if packed is None:
        return None
    names, dtypes, n, data, compressed, rest = packed
    data = zlib.decompress(data) if compressed else data
    arrays, offset = [], 0
    for kind in dtypes:
        dtype = np.dtype(kind)
        arrays.append(np.frombuffer(data, dtype=dtype, count=n, offset=offset))
        offset += n * dtype.itemsize
    return Results(arrays[0], dict(zip(names, arrays[1:])), **rest)


_SCENARIOS = {}   # this worker's unpacked scenarios, by digest


def _home():
    """This worker's folder for the FMUs and scenarios it was sent."""
    from distributed import get_worker
    return Path(get_worker().local_directory) / "hydraulic-vsc"


def _stored(folder, key, data, suffix):
    """The file of `data` under its digest `key` in folder: written (atomically) if missing or changed,
    the bytes checked against the digest first, and the file again before it is used."""
    path = folder / f"{key}{suffix}"
    if not path.is_file() or digest(path) != key:
        if hashlib.sha256(data).hexdigest() != key:
            raise CosimError(f"the bytes a Dask worker received for {key[:12]}... do not match their digest")
        _write(path, data)
        if digest(path) != key:
            raise CosimError(f"{path} does not match its digest after writing")
    return path


def _write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _scenario(home, key, data):
    """The scenario of the bundle `data` (digest `key`), its files written to a folder of their own."""
    if key not in _SCENARIOS:
        if hashlib.sha256(data).hexdigest() != key:
            raise CosimError(f"the scenario a Dask worker received does not match its digest {key[:12]}...")
        sc, files = pickle.loads(data)
        folder = home / "scenarios" / key
        for name, content in files.items():   # named by their digest (bundle): a file there is the same
            if not (folder / name).is_file():
                _write(folder / name, content)
        _SCENARIOS.clear()
        _SCENARIOS[key] = dataclasses.replace(sc, folder=folder)
    return _SCENARIOS[key]


def remote_batch(runs, context, *shared):
    """A batch of runs on a Dask worker (batches.run_batch): the FMUs and scenario from the shared futures,
    each run's row and packed columns back."""
    instances, keys, client, kernels, budget = context
    why = mismatch(identity(), client, kernels)
    if why:   # a worker that joined after the sweep's check
        raise CosimError(f"this Dask worker {why}")
    home = _home()
    fmus = {name: _stored(home / "fmus", key, data, ".fmu") for name, key, data in zip(instances, keys, shared)}
    sc = _scenario(home, keys[-1], shared[-1])

    def run(light):
        index, parameters, point, window, isolation, reuse, keep = light
        row, results = run_point((index, sc, parameters, point, fmus, window, isolation, reuse, keep))
        return row, pack(results)
    return batches.run_batch(runs, budget, run)
