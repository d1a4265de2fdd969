"""The wrappers' one vocabulary for their variables, whichever FMI version an FMU is built for.

A wrapper (HydraulicActuator, VSCForceController, RigSensor, SignalSource) is a plain class over Declared:
it declares each variable once, with its kind (float, int, bool), causality, description, unit, range and
the inputs an output depends on, and maps it to the model. The build composes the wrapper with an edition,
`fmi2.Edition` over pythonfmu's Fmi2Slave or `fmi3.Edition` over pythonfmu3's Fmi3Slave, which turns the
declarations into that version's variables and model description (hydraulic_vsc/build.py): a variable
declared here appears in both editions.
"""
import functools
import json
import os
from dataclasses import fields
from typing import NamedTuple, Optional

from ..hvsc_spec.bounds import strict_bounds
from .access import Slot
from .stamps import once


class C:
    """The causalities a wrapper declares (pythonfmu's and pythonfmu3's enums of the same names work too)."""
    input = "input"
    output = "output"
    parameter = "parameter"


class DefaultExperiment(NamedTuple):
    start_time: float
    stop_time: float
    step_size: float
    tolerance: Optional[float] = None


class Declaration(NamedTuple):
    name: str
    kind: type                 # float, int or bool
    causality: str             # input, output or parameter
    variability: str           # FMI's names: continuous, discrete, fixed, tunable
    initial: Optional[str]     # exact (parameters), calculated (outputs), None (inputs)
    description: str
    unit: Optional[str]
    min: Optional[float]
    max: Optional[float]
    depends: tuple             # an output's inputs (direct feedthrough)


def _defaults(resources):
    """{parameter: value} that an SSP export wrote into this copy of the FMU (hydraulic_vsc/ssp.py, DEFAULTS),
    so that a master which does not apply the archive's parameter values runs it all the same."""
    path = os.path.join(resources or "", "hvsc_defaults.json")
    if not resources or not os.path.isfile(path):
        return {}
    with open(path) as f:
        return json.load(f)


def _declaration(name, kind, causality, description, unit, min, max, depends, tunable):
    """The Declaration of declare's arguments: its variability and initial follow from kind and causality."""
    causality = getattr(causality, "name", causality)
    if causality == C.parameter:
        variability, initial = ("tunable" if tunable else "fixed"), "exact"
    else:
        variability = "continuous" if kind is float else "discrete"
        initial = "calculated" if causality == C.output else None
    return Declaration(name, kind, causality, variability, initial, description, unit, min, max,
                       depends if causality == C.output else ())


@functools.cache
def _fields(table_class):
    """((name, kind, description, unit, min, max) of each field, the strict lower bounds) of a parameter
    dataclass: a field that must be strictly above its min (`positive`) declares no min (declare_parameters)."""
    entries = tuple((f.name, type(f.default), f.metadata["description"], f.metadata.get("unit"),
                     None if f.metadata.get("positive") else f.metadata.get("min"), f.metadata.get("max"))
                    for f in fields(table_class))
    return entries, strict_bounds(table_class)


class Declared:
    """What the wrappers share across FMI versions; an edition supplies `_register` (one variable of its
    version) and `Status` (its status enum), and writes `declared` into its model description."""
    description = None
    default_experiment = None
    independent = "time"   # the name of the independent variable, where the FMI version has one (3.0)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declared = {}   # variable name -> Declaration, in the order declared
        self.strict = {}     # parameter name -> its exclusive lower bound (hvsc_spec.bounds), for the editions
        self._defaults = _defaults(getattr(self, "resources", None))

    def declare(self, name, kind, causality, description, unit=None, min=None, max=None,
                depends=(), getter=None, setter=None, start=None, tunable=False):
        """Register one variable. Outputs are 'calculated'; a tunable parameter may be set between steps."""
        if getter is None and isinstance(setter, Slot):   # an input held in a list reads from there too
            getter = setter.get
        declaration = once(self, "declaration", len(self.declared), _declaration, name, kind, causality, description,
                           unit, min, max, tuple(depends), tunable)
        self.declared[name] = declaration
        self._register(declaration, getter, setter, start)
        if name in self._defaults:   # as if the master had set it: the defaults of an SSP export's copy
            (setter or (lambda value: setattr(self, name, value)))(kind(self._defaults[name]))

    def declare_parameters(self, table, on_change, tunable=(), skip=(), only=None):
        """Every field of a parameter dataclass instance `table` becomes a parameter (those in `only` if given,
        none in `skip`), fixed unless named in `tunable`; on_change(name) follows every set. A field that must
        be strictly above its min (`positive`) declares no min: FMI's min is inclusive, and a tool that offers
        the declared bound must get a value the FMU accepts; its bound is declared in the tool's annotation
        instead (hvsc_spec.bounds)."""
        entries, strict = _fields(type(table))
        self.strict.update(strict)
        for name, kind, description, unit, low, high in entries:
            if name in skip or (only is not None and name not in only):
                continue

            def setter(value, name=name, kind=kind):
                setattr(table, name, kind(value))
                on_change(name)

            self.declare(name, kind, C.parameter, description, unit=unit, min=low, max=high,
                         getter=lambda name=name: getattr(table, name), setter=setter, tunable=name in tunable)

    def log_error(self, message):
        self.log(message, self.Status.error)

    def fail(self, message):
        """Log an error through the FMI logger and raise, which the wrapper reports as Fatal."""
        self.log_error(message)
        raise ValueError(message)


def unit_definitions(root, units, base_units):
    """A UnitDefinitions element of `units` (names), each with its SI BaseUnit where `base_units` knows it
    (so a master can convert to another tool's units), inserted after CoSimulation; None if no units."""
    if not units:
        return None
    definitions = root.makeelement("UnitDefinitions", {})
    for name in sorted(units):
        unit = definitions.makeelement("Unit", {"name": name})
        if name in base_units:
            unit.append(unit.makeelement("BaseUnit", {k: str(v) for k, v in base_units[name].items()}))
        definitions.append(unit)
    root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    return definitions


def bound_text(value, kind):
    """A min or max attribute as FMI writes it: a float's repr, a whole number's digits."""
    return repr(float(value)) if kind is float else str(int(value))
