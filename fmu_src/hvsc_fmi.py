"""What pythonfmu leaves out of a model description (units, ranges, dependencies, initial unknowns),
and a guard against its error path.

Bundled into both FMUs (a module name of its own, since FMUs share sys.modules in a process).
The slaves declare their variables through `DescribedSlave.declare`, which registers the
pythonfmu variable and remembers the attributes that `to_xml` adds.
"""
import ctypes
import functools
from dataclasses import fields

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status, Fmi2Variability

_TYPES = {float: Real, int: Integer, bool: Boolean}
# The units the project's FMUs use, as exponents of SI base units (FMI 2.0 BaseUnit).
BASE_UNITS = {"N": dict(kg=1, m=1, s=-2), "Pa": dict(kg=1, m=-1, s=-2), "m": dict(m=1), "m/s": dict(m=1, s=-1),
              "s": dict(s=1), "kg": dict(kg=1), "m2": dict(m=2), "m3": dict(m=3), "kg/m3": dict(kg=1, m=-3),
              "N/m": dict(kg=1, s=-2), "N.s/m": dict(kg=1, s=-1)}

# The methods pythonfmu's binary calls; an exception escaping any of them becomes fmi2Fatal.
_CALLBACKS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
              "terminate", "get_real", "get_integer", "get_boolean", "get_string",
              "set_real", "set_integer", "set_boolean", "set_string")


def _survive_fatal(method):
    """Keep the slave valid after pythonfmu's Fatal path.

    On an exception, pythonfmu's PySlaveInstance releases the slave, its class and its log queue in
    its exception handler and again when the instance is freed (cleanPyObject runs twice and keeps
    the pointers), leaving dangling objects that crash the host's garbage collector later (seen here
    in a core dump: a VSCForceController instance with a freed attribute). One extra reference
    each, taken once per exception, keeps them alive: a small leak per failed instance.
    """
    @functools.wraps(method)
    def guarded(self, *args):
        try:
            return method(self, *args)
        except BaseException as e:
            if not getattr(e, "_hvsc_kept", False):  # nested guarded calls take the references once
                for obj in (self, type(self), self.log_queue):
                    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
                e._hvsc_kept = True
            raise
    return guarded


class DescribedSlave(Fmi2Slave):
    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name in _CALLBACKS:
            if name in cls.__dict__:
                setattr(cls, name, _survive_fatal(cls.__dict__[name]))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._extra = {}          # variable name -> dict of unit / min / max
        self._depends = {}        # output name -> input names it depends on directly

    def declare(self, name, kind, causality, description, unit=None, min=None, max=None,
                depends=(), getter=None, setter=None, start=None):
        """Register one variable. kind is float, int or bool; outputs are 'calculated'."""
        if causality == Fmi2Causality.output:
            options = dict(variability=Fmi2Variability.discrete if kind is not float
                           else Fmi2Variability.continuous, initial=Fmi2Initial.calculated)
            self._depends[name] = tuple(depends)
        elif causality == Fmi2Causality.input:
            options = dict(variability=Fmi2Variability.discrete if kind is not float
                           else Fmi2Variability.continuous)
        else:
            options = dict(variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact)
        var = _TYPES[kind](name, causality=causality, description=description,
                           getter=getter, setter=setter, start=start, **options)
        self.register_variable(var)
        self._extra[name] = dict(unit=unit, min=min, max=max)

    def declare_parameters(self, table, on_change):
        """Every field of a parameter dataclass instance `table` becomes a fixed parameter."""
        for f in fields(table):
            kind = type(f.default)

            def setter(value, name=f.name, kind=kind):
                setattr(table, name, kind(value))
                on_change()

            self.declare(f.name, kind, Fmi2Causality.parameter, f.metadata["description"],
                         unit=f.metadata.get("unit"), min=f.metadata.get("min"), max=f.metadata.get("max"),
                         getter=lambda name=f.name: getattr(table, name), setter=setter)

    def fail(self, message):
        """Log an error through the FMI logger and raise, which the wrapper reports as fmi2Fatal."""
        self.log(message, Fmi2Status.error)
        raise ValueError(message)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        variables = root.find("ModelVariables")
        index = {}
        for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
            name = sv.get("name")
            index[name] = i
            typed = sv[0]
            for key, value in self._extra.get(name, {}).items():
                if value is None or (key == "unit" and typed.tag != "Real"):  # FMI 2: units on Reals only
                    continue
                typed.set(key, value if key == "unit" else repr(float(value)) if typed.tag == "Real"
                          else str(int(value)))
        units = sorted({u for sv in variables.iter("Real") for u in [sv.get("unit")] if u})
        if units:
            unit_defs = root.makeelement("UnitDefinitions", {})
            for u in units:
                unit = root.makeelement("Unit", {"name": u})
                if u in BASE_UNITS:   # SI exponents, so a master can convert to another tool's units
                    unit.append(root.makeelement("BaseUnit", {k: str(v) for k, v in BASE_UNITS[u].items()}))
                unit_defs.append(unit)
            root.insert(list(root).index(root.find("CoSimulation")) + 1, unit_defs)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = structure.makeelement("Outputs", {})
        initial = structure.makeelement("InitialUnknowns", {})
        for name, inputs in self._depends.items():
            deps = " ".join(str(index[n]) for n in inputs)
            outputs.append(outputs.makeelement("Unknown", {"index": str(index[name]), "dependencies": deps}))
            initial.append(initial.makeelement("Unknown", {"index": str(index[name])}))
        if len(outputs):
            structure.append(outputs)
            structure.append(initial)
        return root


for _name in _CALLBACKS:  # the callbacks that DescribedSlave inherits from Fmi2Slave
    setattr(DescribedSlave, _name, _survive_fatal(getattr(Fmi2Slave, _name)))
