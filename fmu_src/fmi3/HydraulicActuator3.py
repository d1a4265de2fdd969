"""FMI 3.0 co-simulation wrapper of the actuator model (pythonfmu3): the same hvsc_model.plant as the FMI 2.0 FMU,
the same variables, units and dependencies. Its own model name: pythonfmu and pythonfmu3 FMUs share
sys.modules in a process, and a script module called HydraulicActuator would shadow the FMI 2.0 one."""
from dataclasses import fields

from pythonfmu3 import (Boolean, DefaultExperiment, Fmi3Causality as C, Fmi3Slave, Fmi3Status, Fmi3Variability as V,
                        Float64)

from hvsc_guard import guard
from hvsc_model.plant import DEFAULT_TOLERANCE, DESCRIPTION, OUTPUTS, PlantParameters
from hvsc_plant_slot import PlantSlot
from hvsc_model.hvsc_spec import BASE_UNITS


class HydraulicActuator3(PlantSlot, Fmi3Slave):
    description = DESCRIPTION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.params = PlantParameters()
        self.valve_dynamics = True
        self.tolerance = DEFAULT_TOLERANCE
        self.time = 0.0
        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous))
        self.register_variable(Float64("u", causality=C.input, variability=V.continuous, start=0.0, unit="1",
                                       description="valve command (spool travel x_sp = k_sp u)",
                                       setter=self._set_command))
        for name, unit, text in OUTPUTS:
            self.register_variable(Float64(name, causality=C.output, variability=V.continuous, unit=unit,
                                           description=text, getter=lambda name=name: self.model.outputs[name]))
        for f in fields(self.params):
            self.register_variable(Float64(f.name, causality=C.parameter, variability=V.fixed, start=f.default,
                                           unit=f.metadata["unit"], description=f.metadata["description"],
                                           getter=lambda name=f.name: getattr(self.params, name),
                                           setter=lambda value, name=f.name: self._set_parameter(name, value)))
        self.register_variable(Boolean("valve_dynamics", causality=C.parameter, variability=V.fixed, start=True,
                                       description="true: spool follows eq (1); false: x_sp = k_sp u at once"))
        self.register_variable(Float64("tolerance", causality=C.parameter, variability=V.fixed,
                                       start=DEFAULT_TOLERANCE, unit="1", description="integrator rtol"))

    def to_xml(self, model_options=dict()):
        """Adds what pythonfmu3 leaves out: UnitDefinitions (with SI base units), and output dependencies,
        without which every output would depend on u."""
        root = super().to_xml(model_options)
        units = sorted({v.get("unit") for v in root.find("ModelVariables") if v.get("unit")})
        definitions = root.makeelement("UnitDefinitions", {})
        for name in units:
            unit = definitions.makeelement("Unit", {"name": name})
            if name in BASE_UNITS:
                unit.append(unit.makeelement("BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()}))
            definitions.append(unit)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        refs = {v.get("name"): v.get("valueReference") for v in root.find("ModelVariables")}
        for output in root.find("ModelStructure").findall("Output"):
            name = next(n for n, r in refs.items() if r == output.get("valueReference"))
            output.set("dependencies", refs["u"] if name == "x_sp" else "")
        return root

    def _set_parameter(self, name, value):
        setattr(self.params, name, float(value))
        self._reset()

    def model_arguments(self):
        return (self.params,), dict(valve_dynamics=self.valve_dynamics, tolerance=self.tolerance)

    def invalid(self, error):   # pythonfmu3 reports an exception as fmi3Fatal, with this message
        raise ValueError(f"invalid parameter: {error}") from None

    def exit_initialization_mode(self):
        self._reset()
        self.model

    def do_step(self, current_time, step_size):
        problem = self.advance(current_time, step_size)
        if problem:
            self.log(problem, Fmi3Status.error)
            return False
        self.time = current_time + step_size
        return True


guard(HydraulicActuator3, Fmi3Slave, ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode",
                                     "do_step", "terminate", "get_float64", "get_int32", "get_boolean",
                                     "get_string", "set_float64", "set_int32", "set_boolean", "set_string"))
