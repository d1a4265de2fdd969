"""The FMI 3.0 edition of a wrapper (pythonfmu3): the same declarations as FMI 2.0 (fmi2.py) as pythonfmu3
variables, with what pythonfmu3 leaves out (units with their definitions, min and max, output dependencies)
added, the independent variable `time`, its callbacks guarded (guard.py), its Float64 values read and written through
tables (access.py)."""
from pythonfmu3 import Boolean, Float64, Int32
from pythonfmu3 import DefaultExperiment as Experiment3
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability

from ..hvsc_spec import BASE_UNITS
from ..hvsc_spec.bounds import annotate
from .access import FloatTables
from .declared import bound_text, unit_definitions
from .guard import guard
from .stamps import register

# by name, as dicts: Enum[name] is a Python call, and a reset registers every variable again
_VARIABILITY, _INITIAL, _CAUSALITY = (dict(e.__members__) for e in (Fmi3Variability, Fmi3Initial, Fmi3Causality))
_TYPES = {float: Float64, int: Int32, bool: Boolean}

# The methods pythonfmu3's binary calls; an exception escaping any of them becomes fmi3Fatal.
# (get_float64 and set_float64 are access.py's, which guard themselves.)
CALLBACKS = ("enter_initialization_mode", "exit_initialization_mode", "do_step", "terminate",
             "get_int32", "get_boolean", "get_string",
             "set_int32", "set_boolean", "set_string")


def _variable(d, start):
    """The pythonfmu3 variable of the declaration d, without its getter and setter."""
    options = dict(variability=_VARIABILITY[d.variability])
    if d.initial:
        options["initial"] = _INITIAL[d.initial]
    if d.kind is float:
        options["unit"] = d.unit
    return _TYPES[d.kind](d.name, causality=_CAUSALITY[d.causality], description=d.description, start=start,
                          **options)


class Edition(FloatTables):
    """Mixed in between a wrapper and Fmi3Slave: class X3(Wrapper, Edition, Fmi3Slave)."""
    Status = Fmi3Status
    FLOAT, FLOAT_NAME, ARRAYS = Float64, "Float64", True
    get_float64, set_float64 = FloatTables.get_floats, FloatTables.set_floats

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        step = cls.do_step

        def do_step(self, current_time, step_size):   # `time` is the end of the last step taken
            done = step(self, current_time, step_size)
            self._time = current_time + step_size
            return done
        cls.do_step = do_step
        guard(cls, CALLBACKS)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3's __init__ sets these on the instance, hiding the wrapper's class attributes
        self.description = type(self).description
        experiment = type(self).default_experiment
        self.default_experiment = experiment and Experiment3(*experiment)
        self._time = experiment.start_time if experiment else 0.0
        self.register_variable(Float64(self.independent, causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="simulation time",
                                       getter=lambda: self._time))

    def _register(self, d, getter, setter, start):
        if start is None and d.causality != "output":   # pythonfmu3 writes no start of its own
            start = getter() if getter else getattr(self, d.name)
        register(self, _variable, d, start, getter, setter)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        variables = root.find("ModelVariables")
        refs = {v.get("name"): v.get("valueReference") for v in variables}
        for v in variables:
            d = self.declared.get(v.get("name"))
            for key in ("min", "max"):
                if d is not None and getattr(d, key) is not None:
                    v.set(key, bound_text(getattr(d, key), d.kind))
        unit_definitions(root, {v.get("unit") for v in variables if v.get("unit")}, BASE_UNITS)
        names = {ref: name for name, ref in refs.items()}
        for output in root.find("ModelStructure").findall("Output"):
            d = self.declared[names[output.get("valueReference")]]
            output.set("dependencies", " ".join(refs[n] for n in d.depends))
        return annotate(root, self.strict)
