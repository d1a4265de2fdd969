"""A fixed-step co-simulation master for FMI 2.0 co-simulation FMUs.

It knows FMUs, connections between their Real variables, signal sources and parameters; nothing of
what the FMUs model. Couplings, with h the exchange step and t_k = t_0 + k h:

gauss-seidel  At t_k the FMUs are visited in the order of their direct-feedthrough dependencies
              (ModelStructure/Outputs): each gets its inputs, and outputs that depend directly on
              inputs are read again before the next FMU takes them. A controller whose command
              depends directly on its measurements (as VSCForceController's does) thus computes u_k
              from the samples at t_k, and u_k drives the plant over [t_k, t_k + h): no delay.
jacobi        At t_k every FMU gets the outputs read after the previous step, then all step. A
              direct-feedthrough output reaches its destination one step later: the plant gets
              u_(k-1) over [t_k, t_k + h), as in libcosim's and fmpy's SSP fixed-step masters.

Row k of the results holds the values exchanged at t_k: each input as set for the step from t_k,
each output as read for that exchange.
"""
import math
import threading
import time
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, NamedTuple

import numpy as np

from .errors import CosimError
from .fmu import FMU, parse_value
from .isolated import IsolatedFMU
from ..hvsc_spec.signals import make_signal

COUPLINGS = ("gauss-seidel", "jacobi")
FLUSH_EVERY = 500   # exchanges between writes to a sink


class _Port(NamedTuple):
    """One FMU as the stepping loop sees it: column indices, ready-made FMI accessors."""
    inputs: list        # column index of each driven input
    sources: list       # for each driven input: a column index (connection) or a function of t (signal)
    write: Callable     # sets the driven inputs, or None
    outputs: slice      # the FMU's output columns, or None
    read: Callable      # reads the outputs, or None
    feeds: bool         # gauss-seidel: some output depends directly on inputs, read it again after setting them
    step: Callable      # doStep(t, h)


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


@dataclass
class Results:
    time: np.ndarray
    columns: dict                       # "instance.variable" -> np.ndarray, aligned with time
    complete: bool = True
    error: str = ""
    log: dict = field(default_factory=dict)   # instance -> [(status, message), ...]
    units: dict = field(default_factory=dict)  # "instance.variable" -> its declared unit, or None
    loop_s: float = 0.0                        # wall time of the stepping loop alone [s]
    overruns: int = 0                          # real-time runs: exchanges more than a step late
    worst_late_s: float = 0.0                  # real-time runs: the latest of them [s]

    def __getitem__(self, name):
        return self.time if name == "time" else self.columns[name]

    def names(self):
        return ["time", *self.columns]


def split(name):
    """'instance.variable' -> (instance, variable); the variable part may itself contain dots."""
    instance, sep, variable = name.partition(".")
    if not sep or not instance or not variable:
        raise CosimError(f"'{name}' must be INSTANCE.VARIABLE")
    return instance, variable


def unit_of(var):
    """The variable's unit, its own or its declared type's; None if it declares none."""
    return var.unit or (var.declaredType.unit if var.declaredType is not None else None) or None


def parse_connection(connection):
    """(source, dest, (factor, offset) or None) of ["a.y", "b.u"] or {"from", "to", "factor", "offset"}."""
    if isinstance(connection, dict):
        extra = set(connection) - {"from", "to", "factor", "offset"}
        if extra or not {"from", "to"} <= set(connection):
            raise CosimError(f"a connection object has keys from, to and optionally factor, offset "
                             f"(got {sorted(connection)})")
        scaling = None
        if "factor" in connection or "offset" in connection:
            factor, offset = connection.get("factor", 1.0), connection.get("offset", 0.0)
            for label, value in (("factor", factor), ("offset", offset)):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise CosimError(f"connection {connection['from']} -> {connection['to']}: {label} must be a "
                                     f"finite number (got {value!r})")
            scaling = (float(factor), float(offset))
        source, dest = connection["from"], connection["to"]
    elif isinstance(connection, (list, tuple)) and len(connection) == 2:
        (source, dest), scaling = connection, None
    else:
        raise CosimError(f"a connection is [\"a.output\", \"b.input\"] or an object (got {connection!r})")
    if not (isinstance(source, str) and isinstance(dest, str)):
        raise CosimError(f"a connection's ends must be INSTANCE.VARIABLE strings (got {source!r}, {dest!r})")
    return source, dest, scaling


def check_time_grid(step, start_time, stop_time):
    """Number of exchange steps; CosimError for a step <= 0, non-finite times or stop <= start."""
    for label, value in (("step", step), ("start time", start_time), ("stop time", stop_time)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise CosimError(f"{label} must be a finite number (got {value!r})")
    if step <= 0:
        raise CosimError(f"step must be > 0 (got {step!r})")
    if stop_time <= start_time:
        raise CosimError(f"stop time {stop_time!r} must be after start time {start_time!r}")
    n = math.floor((stop_time - start_time) / step + 1e-9)
    if n < 1:
        raise CosimError(f"step {step!r} is longer than the simulated span {stop_time - start_time!r}")
    if n > 50_000_000:
        raise CosimError(f"{n} exchange steps is more than this master records; use a larger step")
    return n


class CoSimulation:
    """FMUs by instance name, connections 'a.y' -> 'b.u', signals into inputs and parameter values."""

    def __init__(self, fmus, connections=(), signals=None, parameters=None, folder=".", verbose=False,
                 names=None, events=(), isolate=False, timeout=None):
        """fmus: {instance: .fmu path}; connections: [source, dest] pairs or {"from", "to", "factor",
        "offset"} (dest = factor * source + offset, for differing units); names: {instance: {system name:
        the FMU's name}} for FMUs whose variables are named otherwise; events: [{"time": t, "set":
        {"instance.name": value}}], tunable parameters set at the first exchange at or after t; isolate: each FMU
        in a worker process of its own (master.isolated), so that a crashing FMU stops the run instead of the
        master; timeout: seconds one FMI call may take, the FMU being killed after that (implies isolate)."""
        names = names or {}
        unknown = set(names) - set(fmus)
        if unknown:
            raise CosimError(f"name map for unknown instance(s) {', '.join(sorted(unknown))}")
        load = partial(IsolatedFMU, timeout=timeout) if isolate or timeout is not None else FMU
        self.fmus = {name: load(path, name, verbose, names.get(name)) for name, path in fmus.items()}
        self.connections, self.scaling = [], {}
        driven = {}
        for connection in connections:
            source, dest, scaling = parse_connection(connection)
            src, dst = self._var(source, ("output",)), self._var(dest, ("input",))
            if src.type != dst.type:
                raise CosimError(f"cannot connect {source} ({src.type}) to {dest} ({dst.type})")
            if src.type != "Real":
                raise CosimError(f"{source} -> {dest}: this master connects Real variables only")
            if dest in driven:
                raise CosimError(f"{dest} is driven twice ({driven[dest]} and {source})")
            units = unit_of(src), unit_of(dst)
            if scaling is None and None not in units and units[0] != units[1]:
                hint = self._conversion(source, dest, *units)
                raise CosimError(f"{source} [{units[0]}] -> {dest} [{units[1]}]: the units differ; give the "
                                 f"connection a factor (and offset): dest = factor * source + offset" +
                                 (f" (their unit definitions say factor {hint[0]:g}, offset {hint[1]:g})"
                                  if hint else ""))
            driven[dest] = source
            self.connections.append((source, dest))
            if scaling is not None:
                self.scaling[dest] = scaling
        self.signals = {}
        for dest, spec in (signals or {}).items():
            if self._var(dest, ("input",)).type != "Real":
                raise CosimError(f"signal into {dest}: only Real inputs take signals")
            if dest in driven:
                raise CosimError(f"{dest} is driven twice ({driven[dest]} and a signal)")
            driven[dest] = "signal"
            try:
                self.signals[dest] = make_signal(spec, dest, folder)
            except ValueError as e:
                raise CosimError(str(e)) from None
        self.events = []
        for event in events or ():
            if not (isinstance(event, dict) and set(event) == {"time", "set"} and isinstance(event["set"], dict)
                    and isinstance(event["time"], (int, float)) and not isinstance(event["time"], bool)
                    and math.isfinite(event["time"])):
                raise CosimError(f'an event is {{"time": seconds, "set": {{"instance.name": value}}}} (got {event!r})')
            changes = {}
            for name, value in event["set"].items():
                var = self._var(name, ("parameter",))
                if var.variability != "tunable":
                    raise CosimError(f"{name} is {var.variability}, not tunable: an event cannot change it")
                try:
                    changes[name] = parse_value(value, var)
                except ValueError as e:
                    raise CosimError(f"event at t = {event['time']:g} s: {split(name)[0]}.{e}") from None
            self.events.append((float(event["time"]), changes))
        self.events.sort(key=lambda e: e[0])
        self.parameters = self.checked(parameters)

    def checked(self, parameters):
        """{"instance.name": value} typed by the FMUs' model descriptions; CosimError naming the first that
        is unknown, a constant, of the wrong type or out of range."""
        typed = {}
        for name, value in (parameters or {}).items():
            var = self._var(name, ("parameter", "input"))
            if var.variability == "constant":
                raise CosimError(f"{name} is a constant and cannot be set")
            try:
                typed[name] = parse_value(value, var)
            except ValueError as e:
                raise CosimError(f"{split(name)[0]}.{e}") from None
        return typed

    def _conversion(self, source, dest, unit_a, unit_b):
        """(factor, offset) from unit_a to unit_b by the FMUs' BaseUnit definitions, or None."""
        a = self.fmus[split(source)[0]].base_units.get(unit_a)
        b = self.fmus[split(dest)[0]].base_units.get(unit_b)
        dims = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
        if a is None or b is None or any(getattr(a, d) != getattr(b, d) for d in dims):
            return None
        return a.factor / b.factor, (a.offset - b.offset) / b.factor

    def _var(self, name, causality):
        instance, variable = split(name)
        if instance not in self.fmus:
            raise CosimError(f"'{name}': no FMU instance '{instance}' (have {', '.join(self.fmus)})")
        return self.fmus[instance].variable(variable, causality)

    def feedthrough_order(self):
        """Instances sorted so that a direct-feedthrough source comes before its destinations."""
        feeds = {name: fmu.feedthrough() for name, fmu in self.fmus.items()}
        after = {name: set() for name in self.fmus}  # instance -> instances it must follow
        for source, dest in self.connections:
            (a, y), (b, _) = split(source), split(dest)
            if feeds[a][y] and a != b:
                after[b].add(a)
            elif feeds[a][y]:
                raise CosimError(f"algebraic loop: {source} depends directly on inputs of {a}, and feeds {dest}")
        order, done = [], set()
        while len(order) < len(after):
            ready = [n for n in after if n not in done and after[n] <= done]
            if not ready:
                loop = ", ".join(sorted(n for n in after if n not in done))
                raise CosimError(f"algebraic loop through direct-feedthrough outputs of {loop}: use jacobi coupling")
            order += ready
            done.update(ready)
        return order

    def run(self, step, stop_time, start_time=0.0, coupling="gauss-seidel", real_time=False, sink=None):
        """Run the system; return Results, or raise RunFailed carrying the rows computed so far.

        real_time: pace the loop to the wall clock, exchange k at k h after the first; an exchange that
        starts more than one step after its time is an overrun (Results.overruns, Results.worst_late_s).
        sink: an object with start(names) and write(times, rows), given the rows as they are computed,
        every FLUSH_EVERY exchanges and at the end (see hydraulic_vsc.files.StreamingCSV).
        """
        if coupling not in COUPLINGS:
            raise CosimError(f"coupling must be one of {', '.join(COUPLINGS)} (got {coupling!r})")
        n = check_time_grid(step, start_time, stop_time)
        order = self.feedthrough_order() if coupling == "gauss-seidel" else list(self.fmus)
        try:
            return self._run(order, n, step, start_time, stop_time, coupling, real_time, sink)
        finally:
            for fmu in self.fmus.values():
                fmu.free()

    def _run(self, order, n, h, t0, stop_time, coupling, real_time=False, sink=None):
        columns, ports = [], []
        for inst in order:
            fmu = self.fmus[inst]
            fmu.instantiate(t0, stop_time)
            ins = [x for x in fmu.names("input") if fmu.variables[x].type == "Real"]
            outs = [x for x in fmu.names("output") if fmu.variables[x].type == "Real"]
            ports.append((inst, ins, outs))
            columns += [f"{inst}.{x}" for x in ins + outs]
        index = {name: i for i, name in enumerate(columns)}
        source_of = {dest: source for source, dest in self.connections}
        values = [0.0] * len(columns)
        rows = np.empty((n + 1, len(columns)))
        times = t0 + h * np.arange(n + 1)
        plan, recorded, sent = [], 0, 0   # rows recorded, and given to the sink

        def flush():   # the rows not yet given to the sink
            nonlocal sent
            if sink is not None and recorded > sent:
                sink.write(times[sent:recorded], rows[sent:recorded])
                sent = recorded
        try:
            for inst, ins, outs in ports:
                fmu = self.fmus[inst]
                own = {var: value for name, value in self.parameters.items()
                       for i, var in [split(name)] if i == inst}
                fmu.set(list(own), list(own.values()), time=t0)
                fmu.enter_initialization()
                driven = [x for x in ins if f"{inst}.{x}" in self.signals or f"{inst}.{x}" in source_of]
                # a column index for a connected input, a function of t for a signal or a scaled connection
                sources = [self._source(f"{inst}.{x}", index[source_of[f"{inst}.{x}"]], values)
                           if f"{inst}.{x}" in source_of else self.signals[f"{inst}.{x}"] for x in driven]
                fmu.set(driven, [values[i] if isinstance(i, int) else i(t0) for i in sources], time=t0)
                fmu.call("exitInitializationMode", time=t0)
                free_inputs = [x for x in ins if x not in driven]
                if free_inputs:  # undriven inputs keep their start values; record them once
                    for x, v in zip(free_inputs, fmu.real_reader(free_inputs)()):
                        values[index[f"{inst}.{x}"]] = v
                outputs = slice(index[f"{inst}.{outs[0]}"], index[f"{inst}.{outs[-1]}"] + 1) if outs else None
                plan.append(_Port(
                    inputs=[index[f"{inst}.{x}"] for x in driven], sources=sources,
                    write=fmu.real_writer(driven) if driven else None,
                    outputs=outputs, read=fmu.real_reader(outs) if outs else None,
                    feeds=coupling == "gauss-seidel" and any(fmu.feedthrough()[o] for o in outs),
                    step=fmu.stepper()))
            for p in plan:
                if p.read:
                    values[p.outputs] = p.read()
            # a direct-feedthrough FMU read again before any user takes its outputs needs no read after doStep
            reading = [p for p, later in zip(plan, self._users_later(order)) if p.read and not (p.feeds and later)]

            def read(p, t):
                values[p.outputs] = p.read()
                if not math.isfinite(sum(values[p.outputs])):
                    bad = next(c for c in columns[p.outputs] if not math.isfinite(values[index[c]]))
                    raise CosimError(f"{bad} is {values[index[bad]]} at t = {t:.6g} s")

            started = time.perf_counter()
            overruns, worst = 0, 0.0
            if sink is not None:
                sink.start(["time", *columns])
            events = list(self.events)
            for k in range(n + 1):
                t = t0 + k * h
                if _STOP.is_set():
                    _STOP.clear()   # consumed: this run stops, a later one in the process runs
                    raise KeyboardInterrupt
                while events and events[0][0] <= t + 1e-9 * h:
                    for name, value in events.pop(0)[1].items():
                        inst, var = split(name)
                        self.fmus[inst].set([var], [value], time=t)
                if real_time:
                    late = time.perf_counter() - (started + k * h)
                    if late < 0:
                        time.sleep(-late)
                    elif late > h:
                        overruns, worst = overruns + 1, max(worst, late)
                for p in plan:
                    if p.write:
                        new = [values[s] if isinstance(s, int) else s(t) for s in p.sources]
                        p.write(new)
                        for i, v in zip(p.inputs, new):
                            values[i] = v
                    if p.feeds:
                        read(p, t)
                rows[k] = values
                recorded = k + 1
                if recorded - sent >= FLUSH_EVERY or k == n:
                    flush()
                if k == n:
                    break
                for p in plan:
                    p.step(t, h)
                for p in reading:
                    read(p, t + h)
        except CosimError as e:
            flush()
            raise RunFailed(str(e), self._results(times[:recorded], rows[:recorded], columns, False,
                                                  str(e))) from None
        except KeyboardInterrupt:   # Ctrl-C, or SIGTERM as the CLI maps it: keep the rows computed so far
            flush()
            last = f" after t = {times[recorded - 1]:.6g} s" if recorded else ""
            raise Interrupted(f"interrupted{last}", self._results(times[:recorded], rows[:recorded], columns,
                                                                  False, "interrupted")) from None
        results = self._results(times, rows, columns, True, "")
        results.loop_s = time.perf_counter() - started
        results.overruns, results.worst_late_s = overruns, worst
        return results

    def _users_later(self, order):
        """For each instance in `order`: whether every FMU that takes its outputs comes after it."""
        position = {inst: i for i, inst in enumerate(order)}
        return [all(position[split(dest)[0]] > position[inst] for source, dest in self.connections
                    if split(source)[0] == inst) for inst in order]

    def _source(self, dest, column, values):
        if dest not in self.scaling:
            return column
        factor, offset = self.scaling[dest]
        return lambda t: factor * values[column] + offset

    def _results(self, times, rows, columns, complete, error):
        return Results(times, {c: rows[:, i].copy() for i, c in enumerate(columns)}, complete, error,
                       {name: list(fmu.log) for name, fmu in self.fmus.items()},
                       {c: unit_of(self._var(c, None)) for c in columns})
