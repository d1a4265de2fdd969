"""An FMU run in a worker process of its own, so that its crash or hang stops the run with a message
instead of taking the master down.

The model description is read in the master's process (it is XML, no FMU code runs); the FMU's binary is
loaded only in the worker, which serves the master's calls over a pipe. A call that does not return within
`timeout` seconds kills the worker; a worker that dies (a segfault, an abort) is reported with its signal.
"""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from multiprocessing import Pipe
from pathlib import Path

from .errors import CosimError, Terminated
from .fmu import FMU
from .unzip import session_folder

STARTUP_S = 60.0   # the least time a worker gets to start and load its FMU [s]


def ended(code):
    """How a process with exit code `code` ended: "killed by SIGSEGV", "exit code 1"."""
    return f"killed by {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"


class IsolatedFMU(FMU):
    """An FMU (same interface as master.fmu.FMU) whose instance lives in a worker process.

    timeout: seconds any one FMI call may take before the worker is killed and the run stops (None: no limit).
    """
    in_process = False   # no FMI function of it is this process's to call (master.native)

    def __init__(self, path, instance, verbose=False, names=None, timeout=None):
        super().__init__(path, instance, verbose, names)
        if timeout is not None and not (isinstance(timeout, (int, float)) and 0 < timeout < float("inf")):
            raise CosimError(f"the timeout must be a positive number of seconds (got {timeout!r})")
        self._names, self.timeout = names, timeout
        self._worker = self._conn = self._tmp = None
        self._now = None   # the time of the call in progress, for messages [s]
        self._waiting = False   # a request is out and its reply not read (a Ctrl-C came in between)

    def instantiate(self, start_time, stop_time, tolerance=None):
        # A fresh interpreter running master.worker, not multiprocessing's spawn: that would run the caller's
        # script again in the worker unless it is guarded by if __name__ == "__main__".
        self._conn, child = Pipe()
        package_root = str(Path(__file__).resolve().parents[2])
        # the worker unzips the FMU under a folder of ours, removed here even when the worker is killed
        self._tmp = tempfile.mkdtemp(prefix=f"worker_{self.path.stem}_", dir=session_folder())
        paths = [package_root, *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths), "TMPDIR": self._tmp}
        self._worker = subprocess.Popen([sys.executable, "-m", "hydraulic_vsc.master.worker", str(child.fileno())],
                                        pass_fds=(child.fileno(),), env=env, stdin=subprocess.DEVNULL)
        child.close()
        self._now, self._waiting = start_time, False
        # Starting an interpreter and loading the FMU is no FMI call: on a loaded machine it takes seconds, so
        # it gets at least STARTUP_S whatever the timeout, which is meant for a hung FMU's calls.
        limit = None if self.timeout is None else max(self.timeout, STARTUP_S)
        self._ask("start", "start", str(self.path), self.instance, self.verbose, self._names, limit=limit)
        self._ask("instantiate", "instantiate", start_time, stop_time, tolerance)

    def enter_initialization(self):
        self._ask("enterInitializationMode", "enter_initialization")

    def call(self, function, *args, time=None, **kwargs):
        self._now = time
        return self._ask(function, "call", function, *args, time=time, **kwargs)

    def set(self, names, values, time=None):
        self._now = time
        self._ask("set", "set", names, values, time=time)

    def reader(self, names):
        handle = self._ask("get", "reader", names)
        return lambda: self._ask("get", "use", handle)

    def writer(self, names):
        handle = self._ask("set", "writer", names)
        return lambda values: self._ask("set", "use", handle, list(values))

    def stepper(self):
        handle = self._ask("doStep", "stepper")

        def step(t, h):
            self._now = t
            ended = self._ask("doStep", "use", handle, t, h)
            self._now = t + h
            if ended is not None:   # the FMU asked to end the simulation (master.worker)
                raise Terminated(self.instance, ended)
        return step

    def _ask(self, label, what, *args, limit=..., **kwargs):
        """Send one request and wait for its reply; CosimError for a failed call, a hang or a dead worker.

        limit: seconds to wait for the reply (the instance's timeout unless given; None: no limit)."""
        limit = self.timeout if limit is ... else limit
        if self._conn is None:
            raise CosimError(f"{self.instance}: its worker process is not running")
        when = f" at t = {self._now:.6g} s" if self._now is not None else ""
        self._waiting = True
        try:
            self._conn.send((what, args, kwargs))
            answered = self._conn.poll(limit)
        except (BrokenPipeError, OSError):
            answered = True   # the worker is gone: recv below says so
        if not answered:
            self._stop_worker(kill=True)
            raise CosimError(f"{self.instance}: {label} did not return within {limit:g} s{when}; "
                             f"its worker process was killed")
        try:
            ok, result, log = self._conn.recv()
        except (EOFError, OSError):
            code = self._stop_worker()
            raise CosimError(f"{self.instance}: the FMU's worker process died ({ended(code)}) during {label}{when}"
                             f"{self._last_log()}") from None
        self._waiting = False
        self.log.extend(log)
        if not ok:
            raise CosimError(result)
        return result

    def _stop_worker(self, kill=False):
        """End the worker (kill it at once, or if it does not end by itself); its exit code."""
        worker, self._worker = self._worker, None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        code = None
        if worker is not None:
            try:
                code = None if kill else worker.wait(1.0)
            except subprocess.TimeoutExpired:
                pass
            if code is None:
                worker.kill()
                code = worker.wait()
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None
        return code

    def free(self):
        """Free the instance in the worker and end the worker; always safe to call. A worker still busy with
        an interrupted request is killed: it may be hung, and its next reply would be that request's."""
        if self._worker is not None and self._worker.poll() is None and not self._waiting:
            try:
                self._ask("freeInstance", "free")
            except CosimError:
                pass   # a worker that cannot free is killed below
        self._stop_worker()
