"""The force controller as a sampled system, any structure: command(...) at each sample, advance(h, ...) after it.

This is what the FMU wraps: the memory of every structure lives here, not in the wrapper (eq (22) keeps the
last sample of v for the T_lead option; structure 2 the state of controller.integral; structure 3 that of
controller.adaptive). command() only reads the memory; advance() is the one call that changes it.
"""
from .adaptive import AdaptiveSlidingMode
from .integral import IntegralSlidingMode
from .law import Command, Slope, control
from .parameters import ADAPTIVE, INTEGRAL, ControllerParameters


class ForceController:
    def __init__(self, params: ControllerParameters):
        self.params = params
        self.slope = Slope()          # of v, for the T_lead option
        self.integral = IntegralSlidingMode(params)
        self.adaptive = AdaptiveSlidingMode(params)

    def command(self, F: float, F_d: float, v: float, p_i: float, p_o: float) -> Command:
        """u of the chosen structure from the samples at t_k (F, F_d [N], v [m/s], p_i, p_o [Pa]); the memory
        is not changed."""
        a = self.slope.value(v)
        if self.params.structure == INTEGRAL:
            return self.integral.command(F, F_d, v, p_i, p_o, a)
        if self.params.structure == ADAPTIVE:
            return self.adaptive.command(F, F_d, v, p_i, p_o, a)
        return control(self.params, F, F_d, v, p_i, p_o, a)

    def advance(self, h: float, F: float, F_d: float, v: float, p_i: float, p_o: float, x: float = 0.0) -> None:
        """Take the samples at t_k (the inputs of command(), and the position x [m] that structure 3 uses with
        x_input) into the memory; the next sample is h [s] later."""
        if self.params.structure == INTEGRAL:
            self.integral.advance(h, F, F_d, v, p_i, p_o, self.slope.value(v))
        elif self.params.structure == ADAPTIVE:
            self.adaptive.advance(h, F, F_d, v, x, p_i, p_o, self.slope.value(v))
        self.slope.advance(v, h)

    def observed(self, F: float, F_d: float, x: float):
        """What structure 3 believes at this sample (F, F_d [N], x [m] the inputs): (k_e estimate [N/m], reference
        F_r [N], the position the estimator uses [m]); with another structure the nominal k_e, F and x."""
        if self.params.structure != ADAPTIVE:
            return self.params.k_e, F, x
        a = self.adaptive
        return a.estimator.estimate, a.reference_of(F, F_d)[0], a.position(x)
