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
        self.x_v = 0.0                # the integral of the measured velocity since the start [m]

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
            self.adaptive.advance(h, F, F_d, v, self.position(x), p_i, p_o, self.slope.value(v))
        self.slope.advance(v, h)
        self.x_v += h * v

    def position(self, x: float) -> float:
        """The position structure 3's estimator uses [m]: the input x (x_input) or the integrated velocity."""
        return x if self.params.x_input else self.x_v

    def observed(self, F: float, F_d: float, x: float):
        """What the controller believes at this sample (F, F_d [N], x [m] the inputs): (the k_e its rate scale
        uses [N/m], the reference it follows [N], the position structure 3's estimator uses [m]): structure 3's
        estimate and reference model; structures 1 and 2 the nominal k_e, F_d and the integrated velocity."""
        if self.params.structure != ADAPTIVE:
            return self.params.k_e, F_d, self.x_v
        return self.adaptive.estimator.estimate, self.adaptive.reference_of(F, F_d)[0], self.position(x)
