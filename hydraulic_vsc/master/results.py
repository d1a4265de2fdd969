"""What a run gives back: its Results, or a RunFailed carrying the rows computed so far; and the request to
stop a running loop from a signal handler."""
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .errors import CosimError


class RunFailed(CosimError):
    """The run stopped early; `results` holds the rows computed up to the failure."""

    def __init__(self, message, results):
        super().__init__(message)
        self.results = results


class Interrupted(RunFailed):
    """The run was interrupted (KeyboardInterrupt or request_stop); `results` holds the rows computed so far."""


_STOP = threading.Event()


def request_stop():
    """Ask the running loop (or the next one to start) to stop after the exchange it is in, from a signal
    handler: a KeyboardInterrupt raised inside an FMU's Python code would turn into fmi2Fatal instead."""
    _STOP.set()


def stop_requested():
    return _STOP.is_set()


@dataclass(eq=False)
class Results(Mapping):
    """A run's signals, a read-only mapping of column names to numpy arrays: "time", then "instance.variable"
    in the CSV's order (`list(res)`, `res.keys()`, `res.items()`, `len(res)`, `"plant.F" in res`)."""

    time: np.ndarray
    columns: dict   # "instance.variable" -> np.ndarray, aligned with time (Int64 and UInt64: np.int64, np.uint64, exact)
    complete: bool = True
    error: str = ""
    log: dict = field(default_factory=dict)   # instance -> [(status, message), ...]
    units: dict = field(default_factory=dict)  # "instance.variable" -> its declared unit, or None
    loop_s: float = 0.0                        # wall time of the stepping loop alone [s]
    overruns: int = 0                          # real-time runs: exchanges more than a step late
    worst_late_s: float = 0.0                  # real-time runs: the latest of them [s]
    loops: list = field(default_factory=list)  # gauss-seidel: [(loop description, most passes at one exchange)]
    unrecorded: list = field(default_factory=list)   # "instance.variable" of String outputs (not numbers)
    stopped: tuple = None   # (instance, time [s]) of the FMU that asked to end the simulation, if one did
    native: bool = False    # the exchanges were made in C (master.native), not in Python

    def stop_note(self):
        """'stopped by INSTANCE at t = T s', the run having ended where an FMU asked it to; "" otherwise."""
        return f"stopped by {self.stopped[0]} at t = {self.stopped[1]:.9g} s" if self.stopped else ""

    def __getitem__(self, name):
        return self.time if name == "time" else self.columns[name]

    def __iter__(self):
        return iter(self.names())

    def __len__(self):
        return 1 + len(self.columns)

    def names(self):
        return ["time", *self.columns]
