"""The VSC force control law of the paper (eq 22 with three reaching laws) and a second structure beyond it
(controller.integral), independent of FMI."""
from .law import Command, Slope, control, gamma, reaching_term, reaching_time, sgn, xi
from .integral import IntegralSlidingMode, hydraulic_stiffness, rate_scale
from .parameters import (CONSTANT, CONSTANT_PLUS_PROPORTIONAL, EQ22, INTEGRAL, POWER, PRINTED_FORM, RATE_FORM,
                         ControllerParameters)
from .sampled import ForceController

__all__ = ["Command", "Slope", "ControllerParameters", "control", "gamma", "reaching_term", "reaching_time", "sgn",
           "xi", "ForceController", "IntegralSlidingMode", "hydraulic_stiffness", "rate_scale", "EQ22", "INTEGRAL",
           "CONSTANT", "CONSTANT_PLUS_PROPORTIONAL", "POWER", "RATE_FORM", "PRINTED_FORM"]
