"""The force controller as a sampled system, either structure: command(...) at each sample, advance(h, ...) after it.

This is what the FMU wraps: the memory of either structure lives here, not in the wrapper (eq (22) keeps the
last sample of v for the T_lead option; structure 2 the state of controller.integral). command() only reads the
memory; advance() is the one call that changes it.
"""
from .integral import IntegralSlidingMode
from .law import Command, Slope, control
from .parameters import INTEGRAL, ControllerParameters


class ForceController:
    def __init__(self, params: ControllerParameters):
        self.params = params
        self.slope = Slope()          # of v, for the T_lead option
        self.integral = IntegralSlidingMode(params)

    def command(self, F: float, F_d: float, v: float, p_i: float, p_o: float) -> Command:
        """u of the chosen structure from the samples at t_k (F, F_d [N], v [m/s], p_i, p_o [Pa]); the memory
        is not changed."""
        a = self.slope.value(v)
        if self.params.structure == INTEGRAL:
            return self.integral.command(F, F_d, v, p_i, p_o, a)
        return control(self.params, F, F_d, v, p_i, p_o, a)

    def advance(self, h: float, F: float, F_d: float, v: float, p_i: float, p_o: float) -> None:
        """Take the samples at t_k (the inputs of command()) into the memory; the next sample is h [s] later."""
        if self.params.structure == INTEGRAL:
            self.integral.advance(h, F, F_d, v, p_i, p_o, self.slope.value(v))
        self.slope.advance(v, h)
