"""Co-simulation wrapper of the actuator model (FMI 2.0 and 3.0): maps FMI variables to plant/, nothing more."""
from ..plant import DEFAULT_TOLERANCE, DESCRIPTION, OUTPUTS, PlantParameters, kernel
from .access import Entry
from .declared import C, Declared, DefaultExperiment
from .plant_slot import PlantSlot


# The parameters a fault may change during a run (supply pressure drop, stiffness change, entrained air,
# a valve that saturates...)
TUNABLE = ("p_s", "p_e", "k_e", "x_e", "beta", "d", "tau", "C_d", "x_sp_max")
# one string object, logged by every instance: pythonfmu 0.7 keeps a reference to each message it forwards
KERNEL = f"plant kernel: {kernel()}"


class HydraulicActuator(PlantSlot, Declared):
    description = DESCRIPTION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.log(KERNEL)
        self.params = PlantParameters()
        self.x0, self.v0 = 0.0, 0.0
        self.p_i0 = self.p_o0 = 0.5 * (self.params.p_s + self.params.p_e)
        self.valve_dynamics = True
        self.tolerance = DEFAULT_TOLERANCE
        self.declare("u", float, C.input, "valve command (spool travel x_sp = k_sp u)", unit="1", start=0.0,
                     setter=self._set_command)
        values = self.output_values   # one object: the outputs read in one call are read with one fetch
        for i, (name, unit, text) in enumerate(OUTPUTS):
            self.declare(name, float, C.output, text, unit=unit, depends=("u",) if name == "x_sp" else (),
                         getter=Entry(values, i))
        self.declare_parameters(self.params, self._reset, tunable=TUNABLE)
        for name, unit, text in (("x0", "m", "initial piston position"),
                                 ("v0", "m/s", "initial piston velocity"),
                                 ("p_i0", "Pa", "initial inlet chamber pressure (default p_s/2)"),
                                 ("p_o0", "Pa", "initial outlet chamber pressure (default p_s/2)")):
            self.declare(name, float, C.parameter, text, unit=unit)
        self.declare("valve_dynamics", bool, C.parameter,
                     "true: spool follows eq (1) with time constant tau; false: x_sp = k_sp u at once")
        self.declare("valve_stuck", bool, C.parameter, "true: the spool sticks where it is, whatever u "
                     "(a fault; tunable, so an event can make it stick and free it again)",
                     setter=self._set_stuck, tunable=True)
        self.declare("tolerance", float, C.parameter,
                     "relative error tolerance of the adaptive Dormand-Prince 5(4) integrator", unit="1",
                     min=1e-12, max=1e-2)

    def model_arguments(self):
        return (self.params, self.x0, self.v0, self.p_i0, self.p_o0, self.valve_dynamics, self.tolerance,
                self.valve_stuck), {}

    def invalid(self, error):
        self.fail(f"invalid parameter: {error}")

    def exit_initialization_mode(self):
        self._reset()  # start values may have changed since a get in initialization mode
        self.build_model()
        self.stepping = True

    def do_step(self, current_time, step_size):
        problem = self.advance(current_time, step_size)
        if problem:
            self.log_error(problem)
        return problem is None
