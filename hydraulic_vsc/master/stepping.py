"""The exchange loop of a CoSimulation: initialization, the visits of each exchange point (with algebraic
loops iterated), the steps, the rows recorded.

Everything an exchange needs is made before the first one: per FMU a reader of its recorded outputs and a
writer of its driven inputs over ctypes arrays (master.typed), and per input where its value comes from. A run
whose exchanged variables are all Real scalars, with no algebraic loop, makes the same exchanges in C
(master.native) between its events; this loop makes everyone else's.
"""
import math
import struct
import time
from typing import Callable, NamedTuple

import numpy as np

from .errors import CosimError, Terminated
from .results import _STOP, Interrupted, Results, RunFailed
from . import loops, native, typed
from .typed import NUMERIC, family

FLUSH_EVERY = 500   # exchanges between writes to a sink


class _Port(NamedTuple):
    """One FMU as the stepping loop sees it: column indices, ready-made FMI accessors."""
    inputs: list        # column index of each driven input
    sources: list       # for each driven input: a column index (connection) or a function of t (signal)
    write: Callable     # sets the driven inputs, or None
    outputs: slice      # the FMU's output columns, or None
    read: Callable      # reads the outputs, or None
    feeds: bool         # gauss-seidel: some output depends directly on inputs (those in `fed` are read again)
    fed: list           # the column indices of the outputs that depend directly on a driven input
    step: Callable      # doStep(t, h)
    fmu: object         # the FMU (master.fmu), for master.native

    @property
    def output_columns(self):
        """The column indices of the FMU's outputs, in their order."""
        return list(range(self.outputs.start, self.outputs.stop))


def recorded(fmu, causality):
    """The FMU's variables of a causality that the results record (numbers; Strings are left out)."""
    return [x for x in fmu.names(causality) if family(fmu.variables[x]) in NUMERIC]


def run(system, stages, n, h, t0, stop_time, coupling, real_time=False, sink=None, tolerance=None,
        loop_tolerance=1e-10, loop_passes=100):
    """Run the exchanges of `system` (a CoSimulation) over n steps of h; Results, or RunFailed (Interrupted)
    with the rows computed so far."""
    run = _Exchanges(system, stages, n, h, t0, stop_time, tolerance, sink)
    try:
        plan = _initialize(system, run.ports, coupling, run.index, run.values, t0)
        out = run.loop(plan, stages, real_time, loop_tolerance, loop_passes)
    except CosimError as e:
        run.flush()
        raise RunFailed(str(e), run.results(False, str(e))) from None
    except KeyboardInterrupt:   # Ctrl-C, or SIGTERM as the CLI maps it: keep the rows computed so far
        run.flush()
        last = f" after t = {run.times[run.recorded - 1]:.6g} s" if run.recorded else ""
        raise Interrupted(f"interrupted{last}", run.results(False, "interrupted")) from None
    return out


class _Layout(NamedTuple):
    """The columns of a run of a system's FMUs in an order, which its runs share (CoSimulation.kept): they
    depend only on the FMUs' model descriptions."""
    ports: tuple        # (instance, recorded inputs, recorded outputs) per FMU, in the order
    columns: tuple      # "instance.variable" of each column
    index: dict         # column name -> its index
    starts: tuple       # each column's value until read: its variable's start value (0 without one), what a
                        # connected input gets in initialization mode, before the FMUs' outputs are read
    exact: tuple        # (index, numpy type) of the Int64 and UInt64 columns: float64 rows hold 53 bits, so they
                        # are also kept exactly, beside them
    units: dict         # column name -> its unit or None
    unrecorded: tuple   # "instance.variable" of the outputs not recorded (Strings)

    @classmethod
    def of(cls, system, order):
        ports, columns = [], []
        for inst in order:
            fmu = system.fmus[inst]
            ins, outs = recorded(fmu, "input"), recorded(fmu, "output")
            ports.append((inst, tuple(ins), tuple(outs)))
            columns += [f"{inst}.{x}" for x in ins + outs]
        kinds = {"Int64": np.int64, "UInt64": np.uint64}
        index = {name: i for i, name in enumerate(columns)}
        return cls(tuple(ports), tuple(columns), index,
                   tuple(_start(system.variable(c)) for c in columns),
                   tuple((i, kinds[system.variable(c).type]) for i, c in enumerate(columns)
                         if system.variable(c).type in kinds),
                   {c: system.unit(c) for c in columns},
                   tuple(f"{inst}.{x}" for inst in order for x in system.fmus[inst].names("output")
                         if f"{inst}.{x}" not in index))


class _Exchanges:
    """The columns, values and rows of one run, and its stepping loop."""

    def __init__(self, system, stages, n, h, t0, stop_time, tolerance, sink):
        self.system, self.n, self.h, self.t0, self.sink = system, n, h, t0, sink
        self.order = [inst for stage in stages for inst in stage.members]
        for inst in self.order:
            system.fmus[inst].instantiate(t0, stop_time, tolerance)
        layout = system.kept(("layout", *self.order), lambda: _Layout.of(system, self.order))
        self.layout = layout   # the system's, for all its runs: read, never changed
        self.ports, self.columns, self.index = layout.ports, layout.columns, layout.index
        self.values = list(layout.starts)
        self.rows = np.empty((n + 1, len(self.columns)))
        self.exact = [(i, np.zeros(n + 1, kind)) for i, kind in layout.exact]
        self.times = t0 + h * np.arange(n + 1)
        self.recorded = self.sent = 0   # rows recorded, and given to the sink
        self.stopped = None   # (instance, time) of an FMU that asked to end the simulation
        self.fetchers = {}    # id(port) -> its fetch(t) (fetcher), made when the loop starts
        self.native = False   # the exchanges are made in C (master.native)

    def flush(self):
        """Give the sink the rows not yet given to it."""
        if self.sink is not None and self.recorded > self.sent:
            rows = self.rows[self.sent:self.recorded]
            if self.exact:   # Python ints, written with all their digits
                rows = rows.astype(object)
                for i, column in self.exact:
                    rows[:, i] = column[self.sent:self.recorded].tolist()
            self.sink.write(self.times[self.sent:self.recorded], rows)
            self.sent = self.recorded

    def results(self, complete, error):
        k, system = self.recorded, self.system
        columns = {c: self.rows[:k, i].copy() for i, c in enumerate(self.columns)}
        for i, column in self.exact:
            columns[self.columns[i]] = column[:k].copy()
        return Results(self.times[:k], columns,
                       complete, error, {name: list(fmu.log) for name, fmu in system.fmus.items()},
                       dict(self.layout.units), unrecorded=list(self.layout.unrecorded),
                       stopped=self.stopped, native=self.native)

    def fetcher(self, p, columns=None):
        """fetch(t): the port's outputs (those of the column indices `columns`, a list in the port's order, if
        given) read into the values, made once; CosimError if one is not finite."""
        values, whole = self.values, p.output_columns
        columns = whole if columns is None else columns
        get = p.read if columns == whole else p.fmu.reader(self.names(columns))
        together = columns == list(range(columns[0], columns[-1] + 1))
        outputs = slice(columns[0], columns[-1] + 1) if together else columns
        if together:
            def fetch(t):
                got = get()
                values[outputs] = got
                if not math.isfinite(sum(got)):
                    self.not_finite(outputs, t)
            return fetch

        def fetch_apart(t):   # columns with others between them
            got = get()
            for i, v in zip(outputs, got):
                values[i] = v
            if not math.isfinite(sum(got)):
                self.not_finite(outputs, t)
        return fetch_apart

    def names(self, columns):
        """The FMU's own names of the columns (instance.variable) of the indices `columns`."""
        return [self.columns[i].split(".", 1)[1] for i in columns]

    def not_finite(self, outputs, t):
        """CosimError naming the first of the columns `outputs` (a slice, or a list of indices) whose value is
        not finite, if any."""
        for i in (range(outputs.start, outputs.stop) if outputs.__class__ is slice else outputs):
            if not math.isfinite(self.values[i]):
                raise CosimError(f"{self.columns[i]} is {self.values[i]} at t = {t:.6g} s")

    def read(self, p, t):
        self.fetchers[id(p)](t)

    def apply_events(self, events, t, ports):
        """Set the parameters of the events due at t, then read the changed FMUs' outputs: a tunable
        parameter may change an output at once, and an FMU not visited again (no feedthrough) or a loop's
        member whose inputs did not move would otherwise show and pass on the values from before."""
        changed = {}
        while events and events[0][0] <= t + 1e-9 * self.h:
            for name, value in events.pop(0)[1].items():
                inst, var = name.split(".", 1)
                self.system.fmus[inst].set([var], [value], time=t)
                changed[inst] = ports[inst]
        for p in changed.values():
            if p.read:
                self.read(p, t)

    def last_row(self, plan, stop, k, t, h):
        """An FMU asked to end the simulation in the step from t (stop, a Terminated): the FMUs after it step
        too, every output is read, and the row is recorded at the time the FMU ended at (t + h, or where
        an FMI 2.0 FMU's fmi2LastSuccessfulTime puts it), with the inputs as they were over the step: an
        FMU that has ended takes no more inputs. Results.stopped names it."""
        for p in plan[self.order.index(stop.instance) + 1:]:
            try:
                p.step(t, h)
            except Terminated as also:   # the earliest request ends the run
                stop = also if also.time < stop.time else stop
        self.stopped = (stop.instance, stop.time)
        if stop.time <= t + 1e-9 * h:   # no time passed: row k is the last
            return
        for p in plan:
            if p.read:
                self.read(p, stop.time)
        self.rows[k + 1] = self.values
        for i, column in self.exact:
            column[k + 1] = self.values[i]
        self.times[k + 1] = stop.time
        self.recorded = k + 2
        self.flush()

    def schedule(self, plan, stages):
        """(the visits of an exchange: ports and loops.Loops, the ports to read after doStep, {id(port): the
        output columns its visit reads again} for the ports whose visit reads)."""
        by_instance = dict(zip(self.order, plan))
        # jacobi's stages are the FMUs as listed, without loops: every output is a step old
        visits = [loops.make(s, [by_instance[m] for m in s.members], self.index, self.system) if s.loop else
                  by_instance[s.members[0]] for s in stages]
        # a direct-feedthrough FMU read again before any user takes its outputs needs no read after doStep;
        # a loop's members are read after it, their outputs being the loop's first guess
        in_loop = {id(p) for v in visits if isinstance(v, loops.Loop) for p in v.ports}
        reading = [p for p, later in zip(plan, self.system.users_later(self.order))
                   if p.read and not (p.feeds and later and id(p) not in in_loop)]
        # a port read after doStep anyway reads at its visit only the outputs that depend on the inputs just set:
        # the others, by the FMU's ModelStructure, cannot change when those are set (a loop reads its members whole)
        after = {id(p) for p in reading}
        again = {id(p): p.fed if id(p) in after else p.output_columns
                 for p in visits if p.__class__ is _Port and p.feeds}
        return visits, reading, {i: columns for i, columns in again.items() if columns}

    def visitor(self, visit, again, most, loop_tolerance, loop_passes):
        """visit(t): one visit of an exchange, made once: a loops.Loop solved (its passes counted in `most`), or a
        port's driven inputs set from their sources and its outputs of the columns `again` (schedule's) read
        again; None if there is nothing to do."""
        values = self.values
        if visit.__class__ is loops.Loop:
            def solve(t):
                most[visit.description] = max(most[visit.description],
                                              loops.solve(self, visit, t, loop_tolerance, loop_passes))
            return solve
        p = visit
        fetch = self.fetcher(p, again[id(p)]) if id(p) in again else None
        if not p.write:
            return fetch
        sources, inputs, write = p.sources, p.inputs, p.write

        def exchange(t):
            new = [values[s] if s.__class__ is int else s(t) for s in sources]
            write(new)
            for i, v in zip(inputs, new):
                values[i] = v
            if fetch:
                fetch(t)
        return exchange

    def loop(self, plan, stages, real_time, loop_tolerance, loop_passes):
        """The exchanges: events, visits (loops iterated), the row, the steps; the Results. Runs of Real
        connections without loops make theirs in C (master.native), between the events."""
        system, values, h, t0, n, sink = self.system, self.values, self.h, self.t0, self.n, self.sink
        self.fetchers = {id(p): self.fetcher(p) for p in plan if p.read}
        visits, reading, again = self.schedule(plan, stages)
        most = {v.description: 0 for v in visits if isinstance(v, loops.Loop)}
        fast = None if real_time or most or self.exact else native.exchanges(self, plan, visits, reading, again)
        self.native = fast is not None
        one = None if fast else self.python_exchange(plan, visits, reading, again, most, loop_tolerance,
                                                     loop_passes)
        for p in plan:
            if p.read:
                values[p.outputs] = p.read()
        started = time.perf_counter()
        overruns, worst = 0, 0.0
        if sink is not None:
            sink.start(["time", *self.columns])
        events = list(system.events)
        ports = dict(zip(self.order, plan))
        k = 0
        while k <= n:
            t = t0 + k * h
            if _STOP.is_set():
                _STOP.clear()   # consumed: this run stops, a later one in the process runs
                raise KeyboardInterrupt
            if events and events[0][0] <= t + 1e-9 * h:
                self.apply_events(events, t, ports)
            if real_time:
                late = time.perf_counter() - (started + k * h)
                if late < 0:
                    time.sleep(-late)
                elif late > h:
                    overruns, worst = overruns + 1, max(worst, late)
            if fast is None:
                stop = one(k, t)
            else:   # up to the next event, a sink's flush or the end
                stop = fast.run_to(self, k, min(k + FLUSH_EVERY, n + 1, _due(events, t0, h, k + 1)))
            if self.recorded - self.sent >= FLUSH_EVERY or self.recorded == n + 1:
                self.flush()
            if stop is not None:
                at, stop = stop
                self.last_row(plan, stop, at, t0 + at * h, h)
                break
            k = self.recorded
        out = self.results(True, "")
        out.loop_s = time.perf_counter() - started
        out.overruns, out.worst_late_s, out.loops = overruns, worst, list(most.items())
        return out

    def python_exchange(self, plan, visits, reading, again, most, loop_tolerance, loop_passes):
        """one(k, t): exchange point k in Python (visits, the row, the steps, the reads after them); None, or
        (k, the Terminated of an FMU that asked to end the simulation in the step from t)."""
        values, rows, exact, n = self.values, self.rows, self.exact, self.n
        exchanges = [f for f in (self.visitor(v, again, most, loop_tolerance, loop_passes) for v in visits) if f]
        steps, fetch_after = [p.step for p in plan], [self.fetchers[id(p)] for p in reading]
        # a row goes into its place in `rows` as packed doubles: numpy's conversion of a list cost more
        record, width = struct.Struct(f"{len(values)}d").pack_into, len(values) * rows.itemsize

        def one(k, t):
            for exchange in exchanges:
                exchange(t)
            record(rows, k * width, *values)
            for i, column in exact:
                column[k] = values[i]
            self.recorded = k + 1
            if k == n:
                return None
            try:
                for step in steps:
                    step(t, self.h)
            except Terminated as stop:
                return k, stop
            for fetch in fetch_after:
                fetch(t + self.h)
            return None
        return one


def _due(events, t0, h, k):
    """The first exchange point from k at which the next of `events` is due (as the loop tests it), or
    infinity without one."""
    if not events or not math.isfinite((events[0][0] - t0) / h):
        return math.inf
    k = max(k, math.ceil((events[0][0] - t0) / h) - 1)
    while events[0][0] > t0 + k * h + 1e-9 * h:
        k += 1
    return k


def _initialize(system, ports, coupling, index, values, t0):
    """Parameters, initialization mode, the driven inputs' first values; a _Port per FMU."""
    plan, parameters = [], {}
    for name, value in system.parameters.items():   # each instance's, in their order
        inst, var = name.split(".", 1)
        parameters.setdefault(inst, {})[var] = value
    for inst, ins, outs in ports:
        fmu = system.fmus[inst]
        own = parameters.get(inst, {})
        fmu.set(list(own), list(own.values()), time=t0)
        fmu.enter_initialization()
        driven = system.kept(("driven", inst), lambda: tuple(x for x in ins if f"{inst}.{x}" in system.signals
                                                              or f"{inst}.{x}" in system.source_of))
        # a column index for a connected input, a function of t for a signal or a scaled connection
        sources = [system.source(f"{inst}.{x}", index, values) for x in driven]
        fmu.set(driven, [_typed(values[i] if isinstance(i, int) else i(t0), fmu.variables[x])
                         for i, x in zip(sources, driven)], time=t0)
        fmu.call("exitInitializationMode", time=t0)
        free_inputs = [x for x in ins if x not in driven]
        if free_inputs:  # undriven inputs keep their start values; record them once
            for x, v in zip(free_inputs, fmu.reader(free_inputs)()):
                values[index[f"{inst}.{x}"]] = v
        outputs = slice(index[f"{inst}.{outs[0]}"], index[f"{inst}.{outs[-1]}"] + 1) if outs else None
        depends = fmu.feedthrough()
        plan.append(_Port(
            inputs=[index[f"{inst}.{x}"] for x in driven], sources=sources,
            write=fmu.writer(driven) if driven else None,
            outputs=outputs, read=fmu.reader(outs) if outs else None,
            feeds=coupling == "gauss-seidel" and any(map(depends.get, outs)),
            fed=[index[f"{inst}.{x}"] for x in outs if depends[x] & set(driven)],
            step=fmu.stepper(), fmu=fmu))
    return plan


def _start(var):
    """The variable's start value as a number (whole numbers exact, Booleans 0/1), 0 if it has none."""
    try:
        return typed.number(var.start, var) + 0   # a Boolean as 0/1
    except ValueError:
        return 0.0


def _typed(value, var):
    """A number for fmu.set in initialization mode: Integers and Booleans as Python ints and bools."""
    kind = family(var)
    return value if kind == "Real" else bool(value) if kind == "Boolean" else int(value)
