"""The VSC force control law of the paper (eq 22 with three reaching laws), independent of FMI."""
from .law import Command, Slope, control, gamma, reaching_term, reaching_time, sgn, xi
from .parameters import (CONSTANT, CONSTANT_PLUS_PROPORTIONAL, POWER, PRINTED_FORM, RATE_FORM,
                         ControllerParameters)

__all__ = ["Command", "Slope", "ControllerParameters", "control", "gamma", "reaching_term", "reaching_time", "sgn",
           "xi", "CONSTANT", "CONSTANT_PLUS_PROPORTIONAL", "POWER", "RATE_FORM", "PRINTED_FORM"]
