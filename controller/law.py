"""The variable-structure force control law, eq (22), with the reaching laws of eqs (15), (17), (19).

sigma = F - F_d (eq 9). Eq (22) asks the valve for
    x_sp xi = (A_i^2 + A_o^2) v + R,
which, with x_sp = k_sp u and C = V/beta (eq 11), gives d(sigma)/dt = R/C for a constant F_d.
"""
import math
from typing import NamedTuple

from .parameters import CONSTANT, CONSTANT_PLUS_PROPORTIONAL, RATE_FORM, ControllerParameters


class Command(NamedTuple):
    u: float       # total valve command, saturated to +-u_max [1]
    u_c: float     # continuous (equivalent-control) part (A_i^2 + A_o^2) v / (k_sp xi) [1]
    u_n: float     # reaching-law part R / (k_sp xi) [1]
    sigma: float   # sliding variable F - F_d [N]
    xi: float      # flow gain of Proposition 2 after the guard [m4/s]


def sgn(s: float) -> float:
    return (s > 0.0) - (s < 0.0)


def switch(p: ControllerParameters, sigma: float) -> float:
    """sgn(sigma), or sat(sigma/phi) within the boundary layer phi > 0."""
    if p.phi > 0.0 and abs(sigma) < p.phi:
        return sigma / p.phi
    return sgn(sigma)


def gamma(p: ControllerParameters, sigma: float) -> float:
    """The reaching law gamma(sigma) of eqs (15), (17), (19), so that d(sigma)/dt = -gamma in rate form."""
    if p.reaching_law == CONSTANT:
        return p.K_sigma * switch(p, sigma)
    if p.reaching_law == CONSTANT_PLUS_PROPORTIONAL:
        return p.K_sigma * switch(p, sigma) + p.K_p * sigma
    return p.K_sigma * abs(sigma) ** p.alpha * switch(p, sigma)


def reaching_time(p: ControllerParameters, sigma0: float) -> float:
    """T_r [s] of d(sigma)/dt = -gamma(sigma) from sigma0 [N] to 0 in rate form: eqs (16), (18) (with 1/K_p,
    the paper's 1/K_sigma is a typo) and (20); inf for the power law's alpha = 1 (alpha = 0 is the constant law)."""
    s = abs(sigma0)
    if p.reaching_law == CONSTANT:
        return s / p.K_sigma
    if p.reaching_law == CONSTANT_PLUS_PROPORTIONAL and p.K_p > 0.0:
        return math.log((p.K_sigma + p.K_p * s) / p.K_sigma) / p.K_p
    if p.reaching_law == CONSTANT_PLUS_PROPORTIONAL:   # K_p = 0: the constant law, the limit of the above
        return s / p.K_sigma
    if p.alpha == 1.0:           # the proportional approach: exponential, never at the surface
        return math.inf
    return s ** (1.0 - p.alpha) / (p.K_sigma * (1.0 - p.alpha))


def reaching_term(p: ControllerParameters, sigma: float) -> float:
    """R of eq (22) [m5/s]: -C gamma in rate form (C = V_i/beta), -gamma as printed in the paper."""
    c = p.V_i / p.beta if p.gain_form == RATE_FORM else 1.0
    return -c * gamma(p, sigma)


def xi(p: ControllerParameters, p_i: float, p_o: float, extending: bool) -> float:
    """Flow gain xi of Proposition 2 [m4/s], guarded from below by xi_floor times its mid-pressure value.

    Pressure differences below zero count as zero: the measured pressures may overshoot p_s or p_e,
    and xi must stay positive for the sign of u to be the sign of the bracket.
    """
    # each parameter read once (an attribute lookup each): xi is evaluated at every step
    A_i, A_o, p_s, p_e = p.A_i, p.A_o, p.p_s, p.p_e
    g = p.C_d * p.w * math.sqrt(2.0 / p.rho)
    if extending:
        a, b = p_s - p_i, p_o - p_e
    else:
        a, b = p_i - p_e, p_s - p_o
    value = g * (A_i * math.sqrt(max(a, 0.0)) + A_o * math.sqrt(max(b, 0.0)))
    floor = p.xi_floor * g * (A_i + A_o) * math.sqrt(0.5 * (p_s - p_e))
    return max(value, floor)


def velocity_term(p: ControllerParameters, v: float, a: float = 0.0) -> float:
    """(A_i^2 + A_o^2) v of eq (22) [m5/s], v [m/s] taken T_lead ahead with the acceleration estimate a [m/s2]."""
    return (p.A_i ** 2 + p.A_o ** 2) * (v + p.T_lead * a)


def control(p: ControllerParameters, F: float, F_d: float, v: float, p_i: float, p_o: float,
            a: float = 0.0) -> Command:
    """u of eq (22) from the measured force F [N], velocity v [m/s], pressures p_i, p_o [Pa]; a [m/s2] is
    the acceleration estimate that the option T_lead uses (see ControllerParameters)."""
    sigma = F - F_d
    equivalent = velocity_term(p, v, a)
    R = reaching_term(p, sigma)
    k = p.k_sp * xi(p, p_i, p_o, extending=equivalent + R >= 0.0)
    u_c, u_n = equivalent / k, R / k
    u = min(max(u_c + u_n, -p.u_max), p.u_max)
    return Command(u, u_c, u_n, sigma, k / p.k_sp)


class Slope:
    """The slope of a sampled signal between its last sample and the current value [unit/s]; 0 at first."""

    def __init__(self):
        self.previous = None    # (the sample at the last completed step, that step's length h)

    def advance(self, value, h):
        """A step of length h was taken from the sample `value`."""
        self.previous = (value, h)

    def value(self, current):
        if self.previous is None:
            return 0.0
        v0, h = self.previous
        return (current - v0) / h
