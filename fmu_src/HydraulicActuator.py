"""FMI 2.0 co-simulation wrapper of the actuator model: maps FMI variables to hvsc_plant, nothing more."""
from pythonfmu import DefaultExperiment, Fmi2Causality as C
from pythonfmu.enums import Fmi2Status

from hvsc_fmi import DescribedSlave
from hvsc_plant import DEFAULT_TOLERANCE, HydraulicActuator as Model, PlantParameters

OUTPUTS = (("F", "N", "net hydraulic force on the piston, A_i p_i - A_o p_o"),
           ("x", "m", "piston position"),
           ("v", "m/s", "piston velocity"),
           ("p_i", "Pa", "inlet chamber pressure"),
           ("p_o", "Pa", "outlet chamber pressure"),
           ("x_sp", "m", "servo valve spool displacement"))


class HydraulicActuator(DescribedSlave):
    description = "Electro-hydraulic actuator (valve, two chambers, piston, spring load), eqs (1)-(6) and Table 1"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.params = PlantParameters()
        self.x0, self.v0 = 0.0, 0.0
        self.p_i0 = self.p_o0 = 0.5 * (self.params.p_s + self.params.p_e)
        self.valve_dynamics = True
        self.tolerance = DEFAULT_TOLERANCE
        self.u = 0.0
        self._model = None
        self.declare("u", float, C.input, "valve command (spool travel x_sp = k_sp u)", unit="1", start=0.0,
                     setter=self._set_command)
        for name, unit, text in OUTPUTS:
            self.declare(name, float, C.output, text, unit=unit, depends=("u",) if name == "x_sp" else (),
                         getter=lambda name=name: self.model.outputs[name])
        self.declare_parameters(self.params, self._reset)
        for name, unit, text in (("x0", "m", "initial piston position"),
                                 ("v0", "m/s", "initial piston velocity"),
                                 ("p_i0", "Pa", "initial inlet chamber pressure (default p_s/2)"),
                                 ("p_o0", "Pa", "initial outlet chamber pressure (default p_s/2)")):
            self.declare(name, float, C.parameter, text, unit=unit)
        self.declare("valve_dynamics", bool, C.parameter,
                     "true: spool follows eq (1) with time constant tau; false: x_sp = k_sp u at once")
        self.declare("tolerance", float, C.parameter,
                     "relative error tolerance of the adaptive Dormand-Prince 5(4) integrator", unit="1",
                     min=1e-12, max=1e-2)

    def _reset(self):
        self._model = None

    def _set_command(self, u):
        self.u = u
        if self._model is not None:
            self._model.set_command(u)

    @property
    def model(self):
        if self._model is None:
            try:
                self._model = Model(self.params, self.x0, self.v0, self.p_i0, self.p_o0,
                                    self.valve_dynamics, self.tolerance)
            except ValueError as e:
                self.fail(f"invalid parameter: {e}")
            self._model.set_command(self.u)
        return self._model

    def exit_initialization_mode(self):
        self._model = None  # start values may have changed since a get in initialization mode
        self.model

    def do_step(self, current_time, step_size):
        try:
            self.model.advance(step_size)
        except ArithmeticError as e:
            self.log(f"t={current_time + step_size:g} s: {e} (u={self.u!r})", Fmi2Status.error)
            return False
        return True
