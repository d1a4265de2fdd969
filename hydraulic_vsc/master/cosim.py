"""A fixed-step co-simulation master for FMI 2.0 and 3.0 co-simulation FMUs.

It knows FMUs, connections between their variables (Real, Integer, Enumeration, Boolean, each to its own
type), signal sources and parameters; nothing of what the FMUs model. Couplings, with h the exchange step
and t_k = t_0 + k h:

gauss-seidel  At t_k the FMUs are visited in the order of their direct-feedthrough dependencies
              (ModelStructure/Outputs; an output that declares none depends on every input): each gets
              its inputs, and outputs that depend directly on inputs are read again before the next FMU
              takes them. A controller whose command depends directly on its measurements (as
              VSCForceController's does) thus computes u_k from the samples at t_k, and u_k drives the
              plant over [t_k, t_k + h): no delay. FMUs whose direct-feedthrough connections form a
              cycle (an algebraic loop, master.graph) are visited in turn, again and again, until the
              values on the loop's connections settle (master.stepping).
jacobi        At t_k every FMU gets the outputs read after the previous step, then all step. A
              direct-feedthrough output reaches its destination one step later: the plant gets
              u_(k-1) over [t_k, t_k + h), as in libcosim's and fmpy's SSP fixed-step masters.

Row k of the results holds the values exchanged at t_k: each input as set for the step from t_k,
each output as read for that exchange.
"""
import math
from functools import partial

from . import stepping
from .errors import CosimError, did_you_mean
from .fmu import FMU
from .graph import Stage, stages
from .inputs import table_inputs
from .settings import check_loop_settings, check_time_grid
from .typed import NUMERIC, check_number, family, parse_value
from ..hvsc_spec.signals import make_signal

COUPLINGS = ("gauss-seidel", "jacobi")
FEEDTHROUGH = {"none": False, "all": True, False: False, True: True}   # what a user may state of an FMU
_PLAIN = (bool, int, float, str)   # the types of the parameter values checked() keeps
CHECKED_KEPT = 4096                # how many it keeps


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


def _drive(driven, dest, by):
    """Record in `driven` {input: what drives it} that `by` drives the input `dest`, which nothing else may."""
    if dest in driven:
        raise CosimError(f"{dest} is driven twice ({driven[dest]} and {by})")
    driven[dest] = by


class CoSimulation:
    """FMUs by instance name, connections 'a.y' -> 'b.u', signals into inputs and parameter values."""

    def __init__(self, fmus, connections=(), signals=None, parameters=None, folder=".", verbose=False,
                 names=None, events=(), isolate=False, timeout=None, feedthrough=None, inputs=None):
        """fmus: {instance: .fmu path}; connections: [source, dest] pairs or {"from", "to", "factor",
        "offset"} (dest = factor * source + offset, for differing units; Real only); names: {instance:
        {system name: the FMU's name}} for FMUs whose variables are named otherwise; events: [{"time": t,
        "set": {"instance.name": value}}], tunable parameters set at the first exchange at or after t;
        isolate: each FMU in a worker process of its own (master.isolated), so that a crashing FMU stops the
        run instead of the master; timeout: seconds one FMI call may take, the FMU being killed after that
        (implies isolate); feedthrough: {instance: False or "none" (no output depends directly on an input),
        True or "all" (every output on every input)}, for an FMU whose ModelStructure is wrong or silent;
        inputs: {instance: CSV table of its inputs and tunable parameters} (master.inputs), relative to
        `folder` like the signals' tables."""
        names = names or {}
        self._order = None   # (the FMUs' stated feedthrough, gauss-seidel's stages for it), made at a run
        self._known = {}     # 'instance.variable' -> its model variable, as variable() found it
        self._kept = {}      # what kept() made, by its key
        self._checked = {}   # (name, type, repr) of a parameter's value -> the value checked() made of it
        for label, table in (("name map", names), ("feedthrough", feedthrough or {}), ("inputs", inputs or {})):
            unknown = set(table) - set(fmus)
            if unknown:
                raise CosimError(f"{label} for unknown instance(s) {', '.join(sorted(unknown))}")
        if isolate or timeout is not None:
            from .isolated import IsolatedFMU   # multiprocessing and subprocess only when asked for
            load = partial(IsolatedFMU, timeout=timeout)
        else:
            load = FMU
        self.fmus = {name: load(path, name, verbose, names.get(name)) for name, path in fmus.items()}
        for instance, stated in (feedthrough or {}).items():
            if not isinstance(stated, (bool, str)) or stated not in FEEDTHROUGH:
                raise CosimError(f"feedthrough of {instance}: give none (false) or all (true) (got {stated!r})")
            self.fmus[instance].declared_feedthrough = FEEDTHROUGH[stated]
        driven = {}   # input -> what drives it
        self._connect(connections, driven)
        self.source_of = {dest: source for source, dest in self.connections}
        self.signals = {}
        for dest, spec in (signals or {}).items():
            _drive(driven, dest, "a signal")
            self.signals[dest] = self._signal(dest, spec, folder)
        self.events = self._tables(inputs or {}, folder, driven) + [self._event(event) for event in events or ()]
        self.driven = driven
        self.events.sort(key=lambda e: e[0])
        self.parameters = self.checked(parameters)

    def _connect(self, connections, driven):
        """self.connections [(source, dest)] and self.scaling {dest: (factor, offset)}, checked."""
        self.connections, self.scaling = [], {}
        unscaled = []   # connections whose units differ: all named in one error
        pairs = [(a, b, scaling) for c in connections for source, dest, scaling in [parse_connection(c)]
                 for a, b in self._elementwise(source, dest)]
        for source, dest, scaling in pairs:
            src, dst = self._var(source, ("output",)), self._var(dest, ("input",))
            if src.type != dst.type:
                raise CosimError(f"cannot connect {source} ({src.type}) to {dest} ({dst.type})")
            if family(src) not in NUMERIC:
                raise CosimError(f"{source} -> {dest}: {family(src) or src.type} variables are not connected by "
                                 f"this master "
                                 f"(it connects {', '.join(NUMERIC)})")
            if scaling is not None and family(src) != "Real":
                raise CosimError(f"{source} -> {dest}: only Real connections take a factor and offset")
            _drive(driven, dest, source)
            units = unit_of(src), unit_of(dst)
            if scaling is None and None not in units and units[0] != units[1]:
                unscaled.append((source, dest, units, self._conversion(source, dest, *units)))
            self.connections.append((source, dest))
            if scaling is not None:
                self.scaling[dest] = scaling
        if unscaled:
            raise CosimError(unscaled_message(unscaled))

    def _elementwise(self, source, dest):
        """[(source, dest)]: two FMI 3.0 arrays of one shape connected element by element, else as given."""
        src, dst = self._var(source, ("output",)), self._var(dest, ("input",))
        if family(src) != "Array" and family(dst) != "Array":
            return [(source, dest)]
        if family(src) != family(dst) or src.shape != dst.shape:
            shapes = " and ".join(f"{n} {'x'.join(map(str, v.shape)) or 'a scalar'}"
                                  for n, v in ((source, src), (dest, dst)))
            raise CosimError(f"cannot connect {source} to {dest}: arrays connect to arrays of the same shape "
                             f"(here {shapes}), or element by element ({source}[1] ...)")
        pairs = zip(self.fmus[split(source)[0]].elements[split(source)[1]],
                    self.fmus[split(dest)[0]].elements[split(dest)[1]])
        return [(f"{split(source)[0]}.{a.name}", f"{split(dest)[0]}.{b.name}") for a, b in pairs]

    def _tables(self, inputs, folder, driven):
        """Signals (into self.signals) and events [(time, changes)] of the input tables {instance: path}."""
        events = []
        for instance, table in inputs.items():
            if not isinstance(table, str):
                raise CosimError(f"inputs of {instance}: give the path of a CSV table (got {table!r})")
            functions, changes = table_inputs(self.fmus[instance], instance, table, folder)
            for dest, f in functions.items():
                _drive(driven, dest, f"the table {table}")
                self.signals[dest] = f
            events += changes
        return events

    def _event(self, event):
        """(time, {"instance.name": typed value}) of an event of a scenario, checked."""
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
                changes[name] = parse_value(value, var, self._above(name))
            except ValueError as e:
                raise CosimError(f"event at t = {event['time']:g} s: {split(name)[0]}.{e}") from None
        return float(event["time"]), changes

    def _signal(self, dest, spec, folder):
        """The function of t a signal spec gives for the input `dest`; into an Integer, Enumeration or
        Boolean input only a constant, a step or a table (held between its rows), of values of its type."""
        var = self._var(dest, ("input",))
        kind = family(var)
        if kind not in NUMERIC:
            raise CosimError(f"signal into {dest}: a {var.type} input takes no signal")
        if kind != "Real" and isinstance(spec, dict):
            if spec.get("type") in ("ramp", "sine"):
                raise CosimError(f"signal into {dest}: {dest} is {var.type}; it takes a constant, a step or a "
                                 f"table, not a {spec['type']}")
            if spec.get("type") == "table":
                if spec.get("interpolation", "hold") != "hold":
                    raise CosimError(f"signal into {dest}: {dest} is {var.type}; its table is held between "
                                     f"rows (interpolation hold), not interpolated")
                spec = {**spec, "interpolation": "hold"}
        try:
            f = make_signal(spec, dest, folder)
        except ValueError as e:
            raise CosimError(str(e)) from None
        if kind != "Real":   # every value it can take: the keys of a constant or a step, a table's rows
            for value in getattr(f, "values", None) or [spec[k] for k in ("value", "initial", "final") if k in spec]:
                try:
                    check_number(value, var)
                except ValueError as e:
                    raise CosimError(f"signal {dest}: {dest} {e}") from None
        return f

    def checked(self, parameters):
        """{"instance.name": value} typed by the FMUs' model descriptions; CosimError naming the first that
        is unknown, a constant, of the wrong type or out of range."""
        typed = {}
        for name, value in (parameters or {}).items():
            # a sweep's runs give most values again: a value of a plain type checked once (repr: -0.0 is not 0.0)
            key = (name, value.__class__, repr(value)) if value.__class__ in _PLAIN else None
            if key in self._checked:
                typed[name] = self._checked[key]
                continue
            var = self._var(name, ("parameter", "input"))
            if var.variability == "constant":
                raise CosimError(f"{name} is a constant and cannot be set")
            try:
                typed[name] = parse_value(value, var, self._above(name))
            except ValueError as e:
                raise CosimError(f"{split(name)[0]}.{e}") from None
            if key is not None:
                if len(self._checked) >= CHECKED_KEPT:   # a sweep of many values: kept a while, not for ever
                    self._checked.clear()
                self._checked[key] = typed[name]
        return typed

    def unconnected(self):
        """[(INSTANCE.INPUT, its start value, its unit)] of the inputs that nothing drives (no connection,
        signal or table) and no parameter value sets, so that they keep their start value for the whole run;
        an input whose description says what it does unconnected ("... when unconnected") is left out: its
        model documents that start value as meant."""
        left = []
        for instance, fmu in self.fmus.items():
            for name in fmu.names("input"):
                full, var = f"{instance}.{name}", fmu.variables[name]
                if full in self.driven or full in self.parameters or "unconnected" in (var.description or "").lower():
                    continue
                left.append((full, var.start, unit_of(var)))
        return left

    def _conversion(self, source, dest, unit_a, unit_b):
        """(factor, offset) from unit_a to unit_b by the FMUs' BaseUnit definitions, or None."""
        a = self.fmus[split(source)[0]].base_units.get(unit_a)
        b = self.fmus[split(dest)[0]].base_units.get(unit_b)
        dims = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
        if a is None or b is None or any(getattr(a, d) != getattr(b, d) for d in dims):
            return None
        return a.factor / b.factor, (a.offset - b.offset) / b.factor

    def _above(self, name):
        """The exclusive lower bound the FMU declares for 'instance.name' (FMU.strict), or None."""
        instance, variable = split(name)
        return self.fmus[instance].strict.get(variable)

    def _var(self, name, causality):
        instance, variable = split(name)
        if instance not in self.fmus:
            raise CosimError(f"'{name}': no FMU instance '{instance}' (have {', '.join(self.fmus)})"
                             f"{did_you_mean(instance, self.fmus)}")
        return self.fmus[instance].variable(variable, causality)

    def variable(self, name):
        """The model variable 'instance.variable' (looked up once: every run asks for each column's)."""
        if name not in self._known:
            self._known[name] = self._var(name, None)
        return self._known[name]

    def kept(self, key, make):
        """make(), made once for the system's runs under `key` (hashable): for what depends only on what the
        system was made of (its FMUs' model descriptions, connections and signals), not on a run's parameters."""
        if key not in self._kept:
            self._kept[key] = make()
        return self._kept[key]

    def unit(self, name):
        return unit_of(self.variable(name))

    def stages(self, coupling="gauss-seidel"):
        """The visits of an exchange (master.graph.Stage): gauss-seidel's order and algebraic loops, or
        jacobi's FMUs as listed."""
        if coupling != "gauss-seidel":
            return [Stage((name,), ()) for name in self.fmus]
        stated = tuple(fmu.declared_feedthrough for fmu in self.fmus.values())   # what the order depends on
        if self._order is None or self._order[0] != stated:
            self._order = stated, stages(self.fmus, {name: fmu.feedthrough() for name, fmu in self.fmus.items()},
                                         self.connections)
        return self._order[1]

    def feedthrough_order(self):
        """Instances in gauss-seidel's order: a direct-feedthrough source before its destinations."""
        return [name for stage in self.stages() for name in stage.members]

    def loops(self):
        """The algebraic loops gauss-seidel iterates, described (instances and connections)."""
        return [stage.describe() for stage in self.stages() if stage.loop]

    def run(self, step, stop_time, start_time=0.0, coupling="gauss-seidel", real_time=False, sink=None,
            tolerance=None, loop_tolerance=1e-10, loop_passes=100):
        """Run the system; return Results, or raise RunFailed carrying the rows computed so far.

        real_time: pace the loop to the wall clock, exchange k at k h after the first; an exchange that
        starts more than one step after its time is an overrun (Results.overruns, Results.worst_late_s).
        sink: an object with start(names) and write(times, rows), given the rows as they are computed,
        every stepping.FLUSH_EVERY exchanges and at the end (see hydraulic_vsc.files.StreamingCSV).
        tolerance: the relative tolerance given to every FMU's setupExperiment (None: each FMU's
        DefaultExperiment tolerance, or none). loop_tolerance, loop_passes: an algebraic loop is solved
        when the estimated error of the values on its connections is within loop_tolerance (relative to
        the value, or to its nominal value if larger; master.loops.solve), and fails after
        loop_passes passes.
        """
        if coupling not in COUPLINGS:
            raise CosimError(f"coupling must be one of {', '.join(COUPLINGS)} (got {coupling!r})")
        n = check_time_grid(step, start_time, stop_time)
        check_loop_settings(tolerance, loop_tolerance, loop_passes)
        try:
            return stepping.run(self, self.stages(coupling), n, step, start_time, stop_time, coupling, real_time,
                                sink, tolerance, loop_tolerance, loop_passes)
        finally:
            for fmu in self.fmus.values():
                fmu.free()

    def keep_instances(self, instances):
        """Keep the instances of these FMUs after each run and reset them for the next (FMU.reuse)."""
        for name in instances:
            self.fmus[name].reuse = True

    def close(self):
        """Free every instance, the kept ones too."""
        for fmu in self.fmus.values():
            fmu.close()

    def users_later(self, order):
        """For each instance in `order`: whether every FMU that takes its outputs comes after it."""
        def later():
            position = {inst: i for i, inst in enumerate(order)}
            return [all(position[split(dest)[0]] > position[inst] for source, dest in self.connections
                        if split(source)[0] == inst) for inst in order]
        return list(self.kept(("users later", *order), later))

    def source(self, dest, index, values):
        """Where the input `dest` takes its value from: a column index (a connection), or a function of t
        (a signal, or a scaled connection reading the values of the exchange)."""
        if dest in self.signals:
            return self.signals[dest]
        column = index[self.source_of[dest]]
        if dest not in self.scaling:
            return column
        factor, offset = self.scaling[dest]
        return lambda t: factor * values[column] + offset


def unscaled_message(unscaled):
    """One line naming every connection [(source, dest, (unit, unit), (factor, offset) or None)] whose units
    differ, with the --scale that the FMUs' unit definitions imply for each."""
    named = ", ".join(f"{s} [{a}] -> {d} [{b}]" for s, d, (a, b), _ in unscaled)
    scales = " ".join(f"--scale {d}={f:.12g}" + (f",{o:.12g}" if o else "") for _, d, _, hint in unscaled
                      if hint for f, o in [hint])
    unknown = [d for _, d, _, hint in unscaled if not hint]
    return (f"the units differ on {len(unscaled)} connection(s), {named}: give each a factor (and offset), "
            f"dest = factor * source + offset" + (f"; their unit definitions say {scales}" if scales else "") +
            (f"; no unit definitions give the factor for {', '.join(unknown)}" if unknown else "") +
            ' (in a scenario: {"from": ..., "to": ..., "factor": ...})')
