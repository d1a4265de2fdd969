"""The FMI 2.0 edition of a wrapper (pythonfmu): its declarations as pythonfmu variables, and what pythonfmu
leaves out of a model description (units, ranges, dependencies, initial unknowns) added; its callbacks
guarded (guard.py), its Real values read and written through tables (access.py)."""
from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

from ..hvsc_spec import BASE_UNITS
from ..hvsc_spec.bounds import annotate
from .access import FloatTables
from .declared import Declared, bound_text, unit_definitions
from .guard import guard
from .stamps import register

# by name, as dicts: Enum[name] is a Python call, and a reset registers every variable again
_VARIABILITY, _INITIAL, _CAUSALITY = (dict(e.__members__) for e in (Fmi2Variability, Fmi2Initial, Fmi2Causality))
_TYPES = {float: Real, int: Integer, bool: Boolean}

# The methods pythonfmu's binary calls; an exception escaping any of them becomes fmi2Fatal.
# (get_real and set_real are access.py's, which guard themselves.)
CALLBACKS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
             "terminate", "get_integer", "get_boolean", "get_string",
             "set_integer", "set_boolean", "set_string")


def _variable(d, start):
    """The pythonfmu variable of the declaration d, without its getter and setter."""
    options = dict(variability=_VARIABILITY[d.variability])
    if d.initial:
        options["initial"] = _INITIAL[d.initial]
    return _TYPES[d.kind](d.name, causality=_CAUSALITY[d.causality], description=d.description, start=start,
                          **options)


class Edition(FloatTables):
    """Mixed in between a wrapper and Fmi2Slave: class X(Wrapper, Edition, Fmi2Slave)."""
    Status = Fmi2Status
    FLOAT, FLOAT_NAME = Real, "Real"
    get_real, set_real = FloatTables.get_floats, FloatTables.set_floats

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        guard(cls, CALLBACKS)

    def _register(self, d, getter, setter, start):
        register(self, _variable, d, start, getter, setter)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        variables = root.find("ModelVariables")
        index = {}
        for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
            index[sv.get("name")] = i
            d, typed = self.declared.get(sv.get("name")), sv[0]
            if d is None:
                continue
            if d.unit and typed.tag == "Real":   # FMI 2: units on Reals only
                typed.set("unit", d.unit)
            for key in ("min", "max"):
                if getattr(d, key) is not None:
                    typed.set(key, bound_text(getattr(d, key), d.kind))
        unit_definitions(root, {u for sv in variables.iter("Real") for u in [sv.get("unit")] if u}, BASE_UNITS)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = structure.makeelement("Outputs", {})
        initial = structure.makeelement("InitialUnknowns", {})
        for d in self.declared.values():
            if d.causality == "output":
                deps = " ".join(str(index[n]) for n in d.depends)
                outputs.append(outputs.makeelement("Unknown", {"index": str(index[d.name]), "dependencies": deps}))
                initial.append(initial.makeelement("Unknown", {"index": str(index[d.name])}))
        if len(outputs):
            structure.append(outputs)
            structure.append(initial)
        return annotate(root, self.strict)


class DescribedSlave(Declared, Edition, Fmi2Slave):
    """A plain FMI 2.0 slave with the project's declarations (the test FMUs subclass it)."""
