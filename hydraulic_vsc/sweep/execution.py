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
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager

from ..master import request_stop, stop_requested
from ..master.results import _STOP
from .table import NOT_RUN
from .task import run_point

AHEAD = 10_000   # runs started beyond the earliest unfinished one: bounds the rows the writer holds back
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class WorkerDied(Exception):
    """A worker process died (an FMU crashed it, or it was killed): the local pool cannot go on."""


def not_run(index, why="interrupted"):
    return {"run": index, "status": NOT_RUN, "error": why}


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


_TOLD = threading.Event()   # this worker was told to stop: the run in progress consumes its stop request,
                            # so the rest of its batch is left by this


def _told_to_stop(signum, frame):
    _TOLD.set()
    request_stop()


def _worker_start():
    """A local worker process: SIGINT and SIGTERM ask its run to stop, and the rest of its batch not to run (see
    the module's docstring); they were blocked from its start (Pool.submit) so that none finds it without these
    handlers."""
    for sig in SIGNALS:
        signal.signal(sig, _told_to_stop)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


BATCH_S = 0.05    # a batch of short runs takes about this long in a worker
MAX_BATCH = 32    # and holds at most this many runs


def run_batch(tasks, budget=2 * BATCH_S):
    """[(run_point's outcome, the run's wall time [s]) or None] of the tasks in turn: once a stop is asked, the
    rest are not run; once the batch has taken `budget` seconds, the rest come back as None, to be sent again (a
    run far slower than those before it holds back no others)."""
    done, began = [], time.perf_counter()
    for task in tasks:
        if _TOLD.is_set() or stop_requested():
            done.append(((not_run(task[0]), None), 0.0))
        elif done and time.perf_counter() - began > budget:
            done.append(None)
        else:
            start = time.perf_counter()
            done.append((run_point(task), time.perf_counter() - start))
    return done


def _cancel(future):
    """Cancel a future no executor runs, and tell its waiters (concurrent.futures.wait counts a cancelled
    future as done only once it is notified, as an executor does)."""
    if not future.done() and future.cancel():
        future.set_running_or_notify_cancel()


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


class Pool(_Futures):
    """Local worker processes. spawn, not fork: a forked child would inherit the parent's loaded FMUs and
    fmpy's logger state.

    Short runs go to the workers in batches: handing a task to a worker and its row back costs about 0.7 ms
    of CPU (pickling, queues, the pool's threads), as much as a run of one exchange step itself. A batch
    holds as many runs as take BATCH_S, from the runs' mean time so far (one run a task until the first
    ones are back; a run of 10 s of the paper's test, tens of ms, goes alone), and the runs a batch has not
    reached after twice that come back and are sent again. Each run keeps a future of its own, so the sweep's
    loop sees runs, not batches."""

    def __init__(self, workers):
        self.pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_worker_start)
        self.workers = workers
        self.batch = 1          # runs a task carries
        self.run_s = None       # a run's mean wall time, from the batches back
        self.waiting = []       # (task, its future) not sent yet
        self.sent = set()       # the pool's futures of the batches not back yet
        self.returned = []      # (task, its future) a batch came back without (filled in the pool's thread)
        self.stopped = False

    @property
    def slots(self):
        return 2 * self.workers * self.batch   # a batch queued behind each one running keeps every worker busy

    def submit(self, task):
        future = Future()
        self.waiting.append((task, future))
        if len(self.waiting) >= self.batch:
            self._send()
        return future

    def _send(self):
        if not self.waiting:
            return
        batch, self.waiting = self.waiting, []
        old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)   # a worker started here inherits the mask
        try:
            sent = self.pool.submit(run_batch, [task for task, _ in batch])
        except (BrokenProcessPool, RuntimeError) as e:   # a worker died since (RuntimeError: the pool shut down)
            for _, f in batch:
                if f.set_running_or_notify_cancel():
                    f.set_exception(BrokenProcessPool(str(e)))
            return
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        self.sent.add(sent)
        sent.add_done_callback(lambda done: self._back(done, batch))

    def _back(self, sent, batch):
        """A batch is back (in the pool's thread): each run's future gets its outcome, or the batch's error; the
        runs it did not reach go back to be sent again."""
        self.sent.discard(sent)
        error = None if sent.cancelled() else sent.exception()
        outcomes = [None] * len(batch) if sent.cancelled() or error else sent.result()
        for (task, f), outcome in zip(batch, outcomes):
            if sent.cancelled():
                _cancel(f)
            elif error:
                if f.set_running_or_notify_cancel():
                    f.set_exception(error)
            elif outcome is None:
                self.returned.append((task, f))
            elif f.set_running_or_notify_cancel():
                f.set_result(outcome[0])
        times = [outcome[1] for outcome in outcomes if outcome is not None and outcome[1] > 0]
        if times:
            mean = sum(times) / len(times)
            self.run_s = mean if self.run_s is None else 0.8 * self.run_s + 0.2 * mean
            self.batch = max(1, min(MAX_BATCH, int(BATCH_S / max(self.run_s, 1e-6))))

    def wait(self, futures, timeout):
        while self.returned:   # sent again, or, once the sweep stops, not run
            task, future = self.returned.pop()
            if self.stopped:
                _cancel(future)
            else:
                self.waiting.insert(0, (task, future))
        if len(self.sent) < self.workers:   # a batch not full goes once a worker may be idle
            self._send()
        return super().wait(futures, timeout)

    def _signal(self, sig):
        for process in list(self.pool._processes.values()):
            try:
                os.kill(process.pid, sig)
            except (ProcessLookupError, AttributeError, TypeError):
                pass

    def interrupt(self, futures):
        self.stopped = True   # the runs a batch comes back without from now on are not run (wait)
        for _, future in self.waiting:   # not sent
            _cancel(future)
        self.waiting = []
        while self.returned:
            _cancel(self.returned.pop()[1])
        for sent in list(self.sent):   # batches not started (their runs' futures are cancelled with them)
            sent.cancel()
        self._signal(signal.SIGTERM)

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
