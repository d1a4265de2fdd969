"""Co-simulation wrapper of the VSC force control law (FMI 2.0 and 3.0): maps FMI variables to controller/.

The outputs are functions of the current inputs (direct feedthrough, declared in ModelStructure):
the master samples the measurements at t_k and the command u_k is held over [t_k, t_k + h).
"""
from ..controller import Command, ControllerParameters, ForceController
from .access import Entry, Slot
from .declared import C, Declared, DefaultExperiment

INPUTS = (("F", "N", "measured hydraulic force"),
          ("F_d", "N", "desired force"),
          ("v", "m/s", "measured piston velocity"),
          ("p_i", "Pa", "measured inlet chamber pressure"),
          ("p_o", "Pa", "measured outlet chamber pressure"))
# optional: structure 3 with x_input reads it; nothing else does, so it may be left unconnected
POSITION = ("x", "m", "measured piston position, read only by structure 3 with x_input; its start value 0 when "
            "unconnected is meant (the estimate then integrates v)")
OUTPUTS = (("u", "1", "valve command u = u_c + u_n, saturated to +-u_max, eq (22) (structure 2: the same sum)"),
           ("u_c", "1", "velocity part of the command, (A_i^2 + A_o^2) v / (k_sp xi) (structure 2: lambda_v "
                        "times it)"),
           ("u_n", "1", "reaching-law part of the command, R / (k_sp xi) (structure 2: the scaled, low-passed "
                        "rate demand, (V_i/beta) g r_f / (k_sp xi))"),
           ("sigma", "N", "sliding variable sigma = F - F_d, eq (9) (every structure)"))
# parameters added after structure 3's variables, declared after them so that those keep their value references
LATER = ("n_f",)
# what the controller believes (ForceController.observed)
OBSERVED = (("k_e_hat", "N/m", "the load stiffness k_e the rate demand is scaled with: structure 3's estimate (the "
                               "nominal k_e until the piston has moved enough), structures 1 and 2 the nominal k_e"),
            ("F_r", "N", "the reference F follows: structure 3's reference model, F_d with structures 1 and 2"),
            ("x_hat", "m", "the position structure 3's stiffness estimate uses (x, or the integral of v; structures 1 "
                         "and 2: the integral of v)"))


class VSCForceController(Declared):
    description = ("Variable-structure (sliding-mode) force controller, eq (22), three reaching laws; structure 2: "
                   "an integral sliding mode for a valve with a lag; structure 3: the same around a reference model, "
                   "with an on-line estimate of the load stiffness")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.params = ControllerParameters()
        half = 0.5 * (self.params.p_s + self.params.p_e)
        self.inputs = [0.0, 0.0, 0.0, half, half, 0.0]   # F, F_d, v, p_i, p_o, x: law.advance's after h
        self._evaluated = None
        self.law = ForceController(self.params)   # the control law and its memory
        for i, (name, unit, text) in enumerate(INPUTS):
            self.declare(name, float, C.input, text, unit=unit, start=self.inputs[i],
                         setter=Slot(self.inputs, i, self, "_evaluated"))
        evaluated = self.evaluated   # one object: the outputs read in one call are read with one evaluation
        for name, unit, text in OUTPUTS:
            self.declare(name, float, C.output, text, unit=unit, depends=[n for n, _, _ in INPUTS],
                         getter=Entry(evaluated, Command._fields.index(name)))
        self.declare_parameters(self.params, self._invalidate, skip=LATER)
        # structure 3's variables after all others, so the earlier ones keep their value references
        name, unit, text = POSITION
        at = len(INPUTS)   # x's place in inputs: after INPUTS
        self.declare(name, float, C.input, text, unit=unit, start=self.inputs[at],
                     setter=Slot(self.inputs, at, self, "_evaluated"))
        for i, (name, unit, text) in enumerate(OBSERVED, start=len(Command._fields)):
            self.declare(name, float, C.output, text, unit=unit, depends=["F", "F_d", "x"],
                         getter=Entry(evaluated, i))
        self.declare_parameters(self.params, self._invalidate, only=LATER)

    def _invalidate(self, name=None):
        self._evaluated = None

    def evaluated(self):
        """The command's fields (Command), then the observed values (OBSERVED), of the current inputs: made
        once until an input, a parameter or the law's memory changes, so that the outputs read at a step
        evaluate the law once; reading them changes no memory (do_step's law.advance is what does)."""
        if self._evaluated is None:
            F, F_d, v, p_i, p_o, x = self.inputs
            self._evaluated = (*self.law.command(F, F_d, v, p_i, p_o), *self.law.observed(F, F_d, x))
        return self._evaluated

    def exit_initialization_mode(self):
        try:
            self.params.validate()
        except ValueError as e:
            self.fail(f"invalid parameter: {e}")
        self._evaluated = None

    def do_step(self, current_time, step_size):
        # the law's memory takes in the sample at current_time; the next command depends on it (T_lead, structures 2, 3)
        self.law.advance(step_size, *self.inputs)
        self._evaluated = None
        return True
