"""What pythonfmu leaves out of a model description (units, ranges, dependencies, initial unknowns),
and its error path guarded (hvsc_guard).

Bundled into both FMUs (a module name of its own, since FMUs share sys.modules in a process).
The slaves declare their variables through `DescribedSlave.declare`, which registers the
pythonfmu variable and remembers the attributes that `to_xml` adds.
"""
from dataclasses import fields

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status, Fmi2Variability

from hvsc_guard import guard
from hvsc_model.hvsc_spec import BASE_UNITS

_TYPES = {float: Real, int: Integer, bool: Boolean}


# The methods pythonfmu's binary calls; an exception escaping any of them becomes fmi2Fatal.
_CALLBACKS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
              "terminate", "get_real", "get_integer", "get_boolean", "get_string",
              "set_real", "set_integer", "set_boolean", "set_string")


class DescribedSlave(Fmi2Slave):
    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        guard(cls, Fmi2Slave, [name for name in _CALLBACKS if name in cls.__dict__])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._extra = {}          # variable name -> dict of unit / min / max
        self._depends = {}        # output name -> input names it depends on directly

    def declare(self, name, kind, causality, description, unit=None, min=None, max=None,
                depends=(), getter=None, setter=None, start=None, tunable=False):
        """Register one variable. kind is float, int or bool; outputs are 'calculated'; a tunable
        parameter may be set between steps."""
        if causality == Fmi2Causality.output:
            options = dict(variability=Fmi2Variability.discrete if kind is not float
                           else Fmi2Variability.continuous, initial=Fmi2Initial.calculated)
            self._depends[name] = tuple(depends)
        elif causality == Fmi2Causality.input:
            options = dict(variability=Fmi2Variability.discrete if kind is not float
                           else Fmi2Variability.continuous)
        else:
            options = dict(variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
                           initial=Fmi2Initial.exact)
        var = _TYPES[kind](name, causality=causality, description=description,
                           getter=getter, setter=setter, start=start, **options)
        self.register_variable(var)
        self._extra[name] = dict(unit=unit, min=min, max=max)

    def declare_parameters(self, table, on_change, tunable=()):
        """Every field of a parameter dataclass instance `table` becomes a parameter, fixed unless named in
        `tunable`; on_change(name) follows every set. A field that must be strictly above its min (`positive`)
        declares no min: FMI's min is inclusive, and a tool that offers the declared bound must get a value
        the FMU accepts."""
        for f in fields(table):
            kind = type(f.default)

            def setter(value, name=f.name, kind=kind):
                setattr(table, name, kind(value))
                on_change(name)

            self.declare(f.name, kind, Fmi2Causality.parameter, f.metadata["description"],
                         unit=f.metadata.get("unit"), max=f.metadata.get("max"),
                         min=None if f.metadata.get("positive") else f.metadata.get("min"),
                         getter=lambda name=f.name: getattr(table, name), setter=setter,
                         tunable=f.name in tunable)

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


guard(DescribedSlave, Fmi2Slave, _CALLBACKS)   # the callbacks it inherits from Fmi2Slave
