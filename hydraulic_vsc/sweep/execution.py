"""Running a sweep's tasks with one loop, whatever runs them (this process, local worker processes, a Dask
cluster: see remote.py): a bounded number of runs in flight, each result handed to the writer as it
arrives, and every way of stopping ending the same way.

Stopping. A terminal's Ctrl-C reaches the whole process group, workers included; `kill` reaches one
process. So workers never stop on a signal themselves: SIGINT or SIGTERM only asks their run to stop after
its current exchange, the run comes back as not run, and the sweep (the parent decides) then stops every
run in flight the same way. SIGINT or SIGTERM to the sweep's process does the same; a second one kills the
runs still going. The runs that finished are in the table, those stopped are marked not run, and
`--resume` runs them again.
"""
import multiprocessing
import os
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager

from ..master import request_stop, stop_requested
from ..master.results import _STOP
from . import batches
from .table import NOT_RUN, failed, not_run
from .task import run_point

AHEAD = 10_000   # runs started beyond the earliest unfinished one: bounds the rows the writer holds back
ALONE_TRIES = 2   # a run whose local worker dies while it runs alone this many times fails (Pool)
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class WorkerDied(Exception):
    """A worker process of a caller's executor died (an FMU crashed it, or it was killed): the sweep cannot go
    on (the local pool goes on: Pool)."""


class _Presses:
    count = 0        # SIGINT/SIGTERM received during this sweep
    in_run = False   # a run is going in this process (InProcess): a second press interrupts it at once


def _press(signum, frame):
    _Presses.count += 1
    request_stop()
    if _Presses.count > 1 and _Presses.in_run:
        raise KeyboardInterrupt


@contextmanager
def stop_signals():
    """SIGINT and SIGTERM handled by the sweep while it runs (in the main thread; elsewhere the caller's
    handling stays)."""
    _Presses.count = 0
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {sig: signal.signal(sig, _press) for sig in SIGNALS}
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def drive(tasks, backend, writer, each=None):
    """Run `tasks` (each (index, ...), in index order) on `backend`, giving each (row, results) to
    writer.add as it ends, then the row to each(row). Returns (finished count, WorkerDied or None, whether
    the sweep was stopped)."""
    tasks = iter(tasks)
    upcoming = next(tasks, None)
    in_flight = {}   # future -> run index
    stopping = asked = False
    died = None
    finished = 0
    try:
        while True:
            while not stopping and upcoming is not None and len(in_flight) < backend.slots \
                    and upcoming[0] - writer.next < AHEAD:
                in_flight[backend.submit(upcoming)] = upcoming[0]
                upcoming = next(tasks, None)
            if not in_flight:
                break
            for future in backend.wait(list(in_flight), 0.2):
                index = in_flight.pop(future)
                try:
                    row, results = backend.outcome(future, index)
                except WorkerDied as e:
                    died, stopping = died or e, True
                    row, results = not_run(index, f"a worker process died ({e})"), None
                writer.add(row, results)
                finished += row["status"] != NOT_RUN
                if each:
                    each(row)
                stopping = stopping or row["status"] == NOT_RUN   # a worker was told to stop: so is the sweep
            stopping = stopping or stop_requested() or _Presses.count > 0
            if stopping and not asked:
                asked = True
                backend.interrupt(list(in_flight))
            if _Presses.count > 1:
                backend.kill()
                break
    except KeyboardInterrupt:
        backend.kill()
        stopping = True
    finally:
        for index in in_flight.values():
            writer.add(not_run(index, "interrupted" if died is None else f"a worker process died ({died})"))
        backend.close()
    if stopping:
        _STOP.clear()   # this sweep's stop request is consumed: a later run in the process runs
    return finished, died, stopping and died is None


class InProcess:
    """Runs in this process, one at a time (workers=1)."""
    slots = 1

    def submit(self, task):
        future = Future()
        _Presses.in_run = True
        try:
            future.set_result(run_point(task))
        except KeyboardInterrupt:   # a second Ctrl-C during the run
            future.set_result((not_run(task[0]), None))
        finally:
            _Presses.in_run = False
        return future

    def wait(self, futures, timeout):
        return futures

    def outcome(self, future, index):
        return future.result()

    def interrupt(self, futures):
        pass

    def kill(self):
        pass

    close = kill


def _told_to_stop(signum, frame):
    batches.told_to_stop()
    request_stop()


def _worker_start():
    """A local worker process: SIGINT and SIGTERM ask its run to stop, and the rest of its batch not to run (see
    the module's docstring); they were blocked from its start (Pool._dispatch) so that none finds it without these
    handlers."""
    for sig in SIGNALS:
        signal.signal(sig, _told_to_stop)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


class _Futures:
    """What the backends of concurrent.futures-style futures do alike."""

    def wait(self, futures, timeout):
        return wait(futures, timeout, FIRST_COMPLETED).done

    def outcome(self, future, index):
        if future.cancelled():
            return not_run(index), None
        try:
            return future.result()
        except BrokenProcessPool as e:
            raise WorkerDied(e) from None


class Pool(batches.Batches, _Futures):
    """Local worker processes, sent short runs in batches (batches.py). spawn, not fork: a forked child would
    inherit the parent's loaded FMUs and fmpy's logger state.

    A worker that dies (an FMU that crashes it, or a kill) breaks the pool, and every run the pool held fails
    with it: a new pool takes over, and those runs are made again one at a time with nothing else in flight,
    so that a run whose worker dies again is the one that killed it. Such a run is made alone once more (a
    worker killed from outside, by a user or the OOM killer, looks the same), and if its worker dies again it fails
    with how the worker ended (killed by SIGSEGV); the others end as they would have, and the sweep goes on."""

    def __init__(self, workers):
        super().__init__(workers)
        self.pool = self._start()
        self.alone = None     # the batch of the one run made alone now, and the pool it went to
        self.crashed = None   # (task, its future) of the run whose worker died while it ran alone
        self.died_alone = {}  # a run's index -> the times its worker died while it ran alone
        self.death = ""       # how the last broken pool's worker ended

    def _start(self):
        return ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_start)

    def _dispatch(self, tasks):
        old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)   # a worker started here inherits the mask
        try:
            return self.pool.submit(batches.run_batch, tasks)
        except (BrokenProcessPool, RuntimeError) as e:   # a worker died since (RuntimeError: the pool shut down)
            failed = Future()
            failed.set_exception(BrokenProcessPool(str(e)))
            return failed
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def _send(self):
        if not self.again and self.alone is None:   # while runs are made again alone, the others wait
            super()._send()

    def _failed(self, batch, error):
        """(In the pool's thread.) A worker died: the runs of its pool are made again alone (`again`, wait)."""
        if not isinstance(error, BrokenProcessPool):
            return super()._failed(batch, error)
        if self.stopped:
            return self._lost(batch)
        if self.alone is not None and batch is self.alone[0]:
            self.crashed = batch[0]   # resolved once its pool is shut down, which tells how the worker ended
        else:
            self.again.extend(batch)

    def wait(self, futures, timeout):
        if self.pool._broken and not self.stopped:
            self._restart()
        if self.crashed is not None and self.alone[1] is not self.pool:
            (task, future), self.crashed, self.alone = self.crashed, None, None
            self.died_alone[task[0]] = self.died_alone.get(task[0], 0) + 1
            if self.died_alone[task[0]] < ALONE_TRIES:
                self.again.insert(0, (task, future))
            else:
                why = f"its worker process died ({self.death}) during the run, each of the {ALONE_TRIES} times alone"
                batches.resolve(future, (failed(task, why), None))
        elif self.alone is not None and self.alone[0][0][1].done():   # the run made alone has ended
            self.alone = None
        if self.stopped:   # a crash not yet told is not run, as what waits to be made again (Batches.wait)
            if self.crashed is not None:
                batches.cancel(self.crashed[1])
                self.crashed = None
        elif self.again and self.alone is None and not self.sent:
            batch = [self.again.pop(0)]
            self.alone = batch, self.pool
            self._post(batch)
        return super().wait(futures, timeout)

    def _restart(self):
        """A new pool for a broken one, and how the broken one's worker ended (once its processes are joined)."""
        from ..master.isolated import ended
        broken, self.pool = self.pool, self._start()
        processes = list((broken._processes or {}).values())
        broken.shutdown(wait=True)
        for future in list(self.sent):   # all sent to the broken pool: one sent as it broke may never be told
            if not future.done():
                future.set_exception(BrokenProcessPool("the pool broke as it was sent"))
        codes = [p.exitcode for p in processes if p.exitcode not in (None, 0, -signal.SIGTERM)]
        self.death = ended(codes[0]) if codes else "it was ended"

    def _abort(self, sent):
        for future in sent:   # batches not started (their runs' futures are cancelled with them)
            future.cancel()
        self._signal(signal.SIGTERM)

    def _signal(self, sig):
        for process in list(self.pool._processes.values()):
            try:
                os.kill(process.pid, sig)
            except (ProcessLookupError, AttributeError, TypeError):
                pass

    def kill(self):
        self._signal(signal.SIGKILL)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class Executor(_Futures):
    """A concurrent.futures-style executor the caller started and keeps (bench's warm pools); its workers
    must see the FMUs' paths."""

    def __init__(self, executor, slots=None):
        self.pool = executor
        self.slots = slots or 2 * (os.cpu_count() or 1)

    def submit(self, task):
        return self.pool.submit(run_point, task)

    def interrupt(self, futures):
        for future in futures:
            future.cancel()

    def kill(self):
        pass

    close = kill
