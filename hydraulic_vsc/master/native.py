"""The stepping loop's exchanges in C (native.c), for a run whose every exchanged variable is a Real (Float64)
scalar read and set in one call per FMU, with no algebraic loop: the same FMI calls with the same values, in
the same order, as stepping.py makes, but without Python between them. A run it does not take, or a machine
without gcc, runs stepping.py's loop; HVSC_NATIVE=0 asks for that loop whatever the run.

native.c is compiled with gcc once per version of its source, into the user's cache folder
($XDG_CACHE_HOME/hydraulic-vsc, else ~/.cache/hydraulic-vsc, else a temporary folder).
"""
import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import weakref
from ctypes import POINTER, Structure, c_bool, c_double, c_int, c_long, c_size_t, c_void_p
from pathlib import Path

import numpy as np

from . import unzip
from .errors import Terminated

SOURCE = Path(__file__).with_name("native.c")
FLAGS = ["-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off"]
SET, GET, STEP = 0, 1, 2   # native.c's kinds of operation
DONE, STATUS, NOT_FINITE, RETURNED = 0, 1, 2, 3


class _Op(Structure):
    _fields_ = [("kind", c_int), ("fmi3", c_int), ("function", c_void_p), ("instance", c_void_p),
                ("vrs", c_void_p), ("n", c_size_t), ("buffer", c_void_p), ("columns", c_void_p),
                ("inputs", c_void_p), ("factor", c_void_p), ("offset", c_void_p), ("scaled", c_void_p),
                ("flags", c_bool * 3), ("last", c_double)]


class _Plan(Structure):
    _fields_ = [("ops", POINTER(_Op)), ("exchange", c_long), ("steps", c_long), ("after", c_long),
                ("values", POINTER(c_double)), ("width", c_long), ("signals", c_void_p), ("n_signals", c_long)]


_PLANS = weakref.WeakKeyDictionary()   # CoSimulation -> (the shape of its last run, that run's Exchanges)
_LIBRARY = {}   # "lib": (the library calling with Python's lock released, holding it), or None; "why"


def _cache():
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    for folder in (Path(base) / "hydraulic-vsc", unzip.root()):   # the user's temporary folder of the master
        try:
            folder.mkdir(parents=True, exist_ok=True)
            if os.access(folder, os.W_OK):
                return folder
        except OSError:
            continue
    return None


def library():
    """(CDLL, PyDLL) of the compiled native.c, or None when it cannot be had (status() says why)."""
    if "lib" not in _LIBRARY:
        folder = _cache()
        if shutil.which("gcc") is None or folder is None:
            _LIBRARY.update(lib=None, why="no gcc" if folder else "no writable cache folder")
        else:
            path = compiled_path(folder)
            try:
                _LIBRARY.update(lib=_load(path), why="")
            except OSError:   # a file left unreadable or cut short (a full disk): made again
                path.unlink(missing_ok=True)
                try:
                    _LIBRARY.update(lib=_load(path), why="")
                except OSError as e:
                    _LIBRARY.update(lib=None, why=str(e).splitlines()[0])
    return _LIBRARY["lib"]


def compiled_path(folder):
    """Where in `folder` the library of this version of native.c (and of FLAGS) is kept."""
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(FLAGS).encode()).hexdigest()[:16]
    return folder / f"native-{digest}-{platform.machine()}.so"


def _load(path):
    if not path.is_file():
        part = path.with_name(f"{path.name}.{os.getpid()}.part")   # workers compiling at once each write their own
        done = subprocess.run(["gcc", *FLAGS, "-o", str(part), str(SOURCE)], capture_output=True, text=True)
        if done.returncode != 0:
            part.unlink(missing_ok=True)
            raise OSError(f"gcc failed: {(done.stderr.strip().splitlines() or ['?'])[0]}")
        os.replace(part, path)
    pair = []
    for kind in (ctypes.CDLL, ctypes.PyDLL):
        lib = kind(str(path))
        lib.hvsc_exchanges.argtypes = [POINTER(_Plan), c_long, c_long, c_long, c_double, c_double, c_void_p,
                                       POINTER(c_long)]
        lib.hvsc_repeat.argtypes = [POINTER(_Plan), c_long, c_long, c_double, c_double]
        lib.hvsc_exchanges.restype = lib.hvsc_repeat.restype = c_int
        pair.append(lib)
    return tuple(pair)


def _off():
    return os.environ.get("HVSC_NATIVE", "1") == "0"


def status():
    """'compiled' or why the exchanges run in Python."""
    if _off():
        return "off (HVSC_NATIVE=0)"
    return "compiled" if library() else _LIBRARY["why"]


def _array(kind, items):
    return (kind * max(len(items), 1))(*items)


def _op(kind, fmu, function, instance, n=0, **arrays):
    """An operation of native.c's plan on `fmu`; arrays: the ctypes arrays its pointer fields point to."""
    return _Op(kind=kind, fmi3=fmu.fmi3, function=ctypes.cast(function, c_void_p), instance=instance, n=n,
               **{name: ctypes.cast(array, c_void_p) for name, array in arrays.items()})


class Exchanges:
    """The C plan of a run's exchanges (the run: a stepping._Exchanges), made before the first; kept for the
    system's next runs while its instances and the plan's shape stay the same (a sweep's worker resets them)."""

    def __init__(self, run, ports, visits, reading, again, calls, library):
        """again: {id(port): the output columns its visit reads again}, as stepping's schedule gives it; calls:
        {id(port): (its set's real_call, its get's real_call, its visit's get's real_call)}, as exchanges() finds
        them."""
        self.keep = []
        system, index = run.system, run.index
        self.signals = []   # the functions of t, each filling its slot after the columns
        ops, self.handlers = [], []
        for p in visits:
            if p.write:
                ops.append(self._set(run, p, system, index, calls[id(p)][0]))
            if id(p) in again:
                ops.append(self._get(p, "get", again[id(p)], calls[id(p)][2]))
        exchange = len(ops)
        for p in ports:
            ops.append(_op(STEP, p.fmu, *p.fmu.step_call()))
            self.handlers.append(("step", p, None))
        for p in reading:
            ops.append(self._get(p, "read", p.output_columns, calls[id(p)][1]))
        self.ops = (_Op * len(ops))(*ops)
        width = len(run.values)
        self.values = (c_double * (width + len(self.signals)))()
        self.plan = _Plan(ops=self.ops, exchange=exchange, steps=len(ports), after=len(ops) - exchange - len(ports),
                          values=self.values, width=width, n_signals=len(self.signals))
        self.where = (c_long * 3)()
        self.call = library[1] if all(p.fmu.python for p in ports) else library[0]

    def _set(self, run, p, system, index, call):
        columns, factor, offset, scaled = [], [], [], []
        for i in p.inputs:
            dest = run.columns[i]
            if dest in system.signals:
                columns.append(len(run.values) + len(self.signals))
                self.signals.append(system.signals[dest])
            else:
                columns.append(index[system.source_of[dest]])
            f, o = system.scaling.get(dest, (1.0, 0.0))
            factor.append(f)
            offset.append(o)
            scaled.append(dest in system.scaling and dest not in system.signals)
        function, instance, vrs, buffer = call
        arrays = dict(vrs=vrs, buffer=buffer, columns=_array(c_long, columns), inputs=_array(c_long, p.inputs),
                      factor=_array(c_double, factor), offset=_array(c_double, offset), scaled=_array(c_bool, scaled))
        self.keep.append(arrays)
        self.handlers.append(("set", p, None))
        return _op(SET, p.fmu, function, instance, len(p.inputs), **arrays)

    def _get(self, p, kind, columns, call):
        """kind: "get" at the visit, "read" after the steps (at t + h); columns: the column each value goes to."""
        function, instance, vrs, buffer = call
        arrays = dict(vrs=vrs, buffer=buffer, columns=_array(c_long, columns))
        self.keep.append(arrays)
        self.handlers.append((kind, p, columns))
        return _op(GET, p.fmu, function, instance, len(columns), **arrays)

    def run_to(self, run, k0, k1):
        """The run's exchange points k0 .. k1 - 1 (rows recorded, as stepping.py's loop records them); None, or
        (k, the Terminated of an FMU that asked to end the simulation in the step from exchange point k).
        CosimError as stepping.py raises it."""
        t0, h, width = run.t0, run.h, len(run.values)
        self.values[:width] = run.values
        table = None
        if self.signals:
            table = np.array([[s(t0 + k * h) for s in self.signals] for k in range(k0, k1)], dtype=np.float64)
            self.plan.signals = table.ctypes.data
        got = self.call.hvsc_exchanges(self.plan, k0, k1, run.n, t0, h, run.rows.ctypes.data, self.where)
        run.values[:] = self.values[:width]
        if got == DONE:
            run.recorded = min(k1, run.n + 1)
            return None
        k, i, status = self.where
        kind, p, columns = self.handlers[i]
        run.recorded = k if i < self.plan.exchange else k + 1
        t = t0 + k * h
        if got == NOT_FINITE:
            run.not_finite(columns, t + h if kind == "read" else t)
        if kind == "step":
            op = self.ops[i]
            try:
                p.fmu.stepped(status, t, h, op.flags[1], op.flags[2], op.last)
            except Terminated as stop:
                return k, stop
        p.fmu.failure("set" if kind == "set" else "get")(status)   # raises


def call_costs(fmu, output, parameter, n=20000):
    """{call: us} of getReal of `output`, setReal of `parameter` and doStep, each made n times from C on the
    instantiated, initialized `fmu`, the best of three: what an FMI call costs the C loop (bench's floor).
    None without the library."""
    import math
    import time
    lib = library()
    if lib is None:
        return None
    values = (c_double * 1)()
    get_f, instance, get_vrs, got = fmu.real_call([output], "Get")
    set_f, _, set_vrs, buffer = fmu.real_call([parameter], "Set")
    step_f, _ = fmu.step_call()
    column = _array(c_long, [0])
    ops = (_Op * 3)(_op(GET, fmu, get_f, instance, 1, vrs=get_vrs, buffer=got, columns=column),
                    _op(SET, fmu, set_f, instance, 1, vrs=set_vrs, buffer=buffer, columns=column, inputs=column),
                    _op(STEP, fmu, step_f, instance))
    plan = _Plan(ops=ops, exchange=3, values=values, width=1)
    call = lib[1] if fmu.python else lib[0]
    costs = {}
    for i, name in enumerate(("getReal", "setReal", "doStep")):
        for _ in range(3):   # the best of three: another process's work only ever adds
            t = time.process_time()
            status = call.hvsc_repeat(plan, i, n, 0.0, 1e-9)
            costs[name] = min(costs.get(name, math.inf), (time.process_time() - t) / n * 1e6)
            if status:
                raise RuntimeError(f"{fmu.instance}: {name} returned status {status}")
    return costs


def exchanges(run, ports, visits, reading, again):
    """The run's Exchanges in C (its visits: ports, no algebraic loop), or None where stepping.py's loop runs
    it: HVSC_NATIVE=0, no compiled library, an FMU in a worker process (--isolate), or a variable exchanged
    that is not a Real (Float64) scalar."""
    if _off() or not all(p.fmu.in_process for p in ports):
        return None
    # what the plan is made of besides the system's connections: its instances (a fresh one is elsewhere), what
    # each visit reads again, the order of the visits and reads (the coupling's)
    position = {id(p): i for i, p in enumerate(ports)}
    shape = (tuple((id(p.fmu), p.fmu.component, tuple(again.get(id(p), ()))) for p in ports),
             tuple(position[id(v)] for v in visits), tuple(position[id(p)] for p in reading))
    kept = _PLANS.get(run.system)
    if kept is not None and kept[0] == shape:
        return kept[1]
    # each port's set, get and visit's get as one call of Reals (typed.real_call; () where it makes none, None
    # where it cannot)
    calls = {id(p): (p.fmu.real_call(run.names(p.inputs), "Set") if p.write else (),
                     p.fmu.real_call(run.names(p.output_columns), "Get") if p.read else (),
                     p.fmu.real_call(run.names(again[id(p)]), "Get") if id(p) in again else ())
             for p in ports}
    lib = library() if None not in (call for port_calls in calls.values() for call in port_calls) else None
    # what the C loop does not take is not looked at again at the system's next runs
    _PLANS[run.system] = shape, lib and Exchanges(run, ports, visits, reading, again, calls, lib)
    return _PLANS[run.system][1]
