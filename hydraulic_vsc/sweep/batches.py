"""Short runs handed to workers several to a task, each run with a future of its own (the sweep's loop,
execution.drive, sees runs, not batches); the local pool (execution.Pool) and a Dask cluster (remote.Dask)
send them this way.

Handing a task to a worker and its row back costs about as much as a run of a few exchange steps itself
(pickling, queues, threads; on Dask the scheduler's bookkeeping too). A batch holds as many runs as take
the backend's batch_s, from the runs' mean time so far (one run a task until the first ones are back; on
the local pool, whose batch_s is 50 ms, a run of 10 s of the paper's test, tens of ms, goes alone), and the
runs a batch has not reached after twice that come back and are sent again, so a run far slower than those
before it holds back no others.
"""
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, wait

from ..master import stop_requested
from .table import not_run
from .task import run_point

BATCH_S = 0.05    # a batch of short runs takes about this long in a worker
MAX_BATCH = 32    # and holds at most this many runs

_TOLD = threading.Event()   # this worker was told to stop: the run in progress consumes its stop request,
                            # so the rest of its batch is left by this


def told_to_stop():
    """This worker was told to stop (its signal handler): the rest of its batch does not run."""
    _TOLD.set()


def run_batch(tasks, budget=2 * BATCH_S, run=run_point):
    """[(run(task), the run's wall time [s]) or None] of the tasks in turn: once a stop is asked, the rest are
    not run; once the batch has taken `budget` seconds, the rest come back as None, to be sent again."""
    done, began = [], time.perf_counter()
    for task in tasks:
        if _TOLD.is_set() or stop_requested():
            done.append(((not_run(task[0]), None), 0.0))
        elif done and time.perf_counter() - began > budget:
            done.append(None)
        else:
            start = time.perf_counter()
            done.append((run(task), time.perf_counter() - start))
    return done


def cancel(future):
    """Cancel a future no executor runs, and tell its waiters (concurrent.futures.wait counts a cancelled
    future as done only once it is notified, as an executor does)."""
    if not future.done() and future.cancel():
        future.set_running_or_notify_cancel()


def resolve(future, result=None, error=None):
    """Give a run's future its result, or its error, unless it was cancelled."""
    if future.set_running_or_notify_cancel():
        if error is None:
            future.set_result(result)
        else:
            future.set_exception(error)


class Batches:
    """The runs' side of a backend that sends batches (submit, wait, interrupt of execution.drive's backends): a
    subclass gives `_dispatch(tasks)` (a future of run_batch's list, with add_done_callback) and `_abort(sent)`
    (the batches sent, on a stop), and keeps `workers` (the tasks that run at once) up to date; it may change
    `_failed(batch, error)` (what a batch's error does to its runs) and `_lost(batch)` (a batch cancelled), and
    puts in `again` the runs of a batch whose worker died, which it makes again its own way."""
    batch_s = BATCH_S   # the time a batch takes in a worker [s]

    def __init__(self, workers):
        self.workers = workers
        self.batch = 1          # runs a task carries
        self.run_s = None       # a run's mean wall time, from the batches back
        self.waiting = []       # (task, its future) not sent yet
        self.sent = set()       # the futures of the batches not back yet
        self.returned = []      # (task, its future) a batch came back without (filled in a callback's thread)
        self.again = []         # (task, its future) to be made again, its worker dead (in a callback's thread)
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
        if self.waiting:
            batch, self.waiting = self.waiting, []
            self._post(batch)

    def _post(self, batch):
        sent = self._dispatch([task for task, _ in batch])
        self.sent.add(sent)
        sent.add_done_callback(lambda done: self._back(done, batch))
        return sent

    def _back(self, sent, batch):
        """A batch is back (in a callback's thread): each run's future gets its outcome, or the batch's error."""
        self.sent.discard(sent)
        try:
            if sent.cancelled():
                return self._lost(batch)
            error = sent.exception()
            outcomes = None if error is not None else sent.result()
        except BaseException as e:   # a future whose state cannot be read (a lost scheduler): the batch's error
            error = e
        if error is not None:
            return self._failed(batch, error)
        self._deliver(batch, outcomes)

    def _deliver(self, batch, outcomes):
        """Each run's future its outcome (run_batch's list); the runs the batch did not reach go back to be sent
        again."""
        for (task, f), outcome in zip(batch, outcomes):
            if outcome is None:
                self.returned.append((task, f))
            else:
                resolve(f, outcome[0])
        times = [outcome[1] for outcome in outcomes if outcome is not None and outcome[1] > 0]
        if times:
            mean = sum(times) / len(times)
            self.run_s = mean if self.run_s is None else 0.8 * self.run_s + 0.2 * mean
            self.batch = max(1, min(MAX_BATCH, int(self.batch_s / max(self.run_s, 1e-6))))

    def _failed(self, batch, error):
        """A batch failed: each of its runs with its error."""
        for _, f in batch:
            resolve(f, error=error)

    def _lost(self, batch):
        """A batch cancelled: its runs are not run."""
        for _, f in batch:
            cancel(f)

    def wait(self, futures, timeout):
        while self.returned:   # sent again, or, once the sweep stops, not run
            task, future = self.returned.pop()
            if self.stopped:
                cancel(future)
            else:
                self.waiting.insert(0, (task, future))
        while self.stopped and self.again:   # nor is what waits to be made again
            cancel(self.again.pop()[1])
        if len(self.sent) < self.workers:   # a batch not full goes once a worker may be idle
            self._send()
        return wait(futures, timeout, FIRST_COMPLETED).done

    def interrupt(self, futures):
        self.stopped = True   # the runs a batch comes back without from now on are not run (wait)
        for _, future in self.waiting:   # not sent
            cancel(future)
        self.waiting = []
        while self.returned:
            cancel(self.returned.pop()[1])
        self._abort(list(self.sent))
