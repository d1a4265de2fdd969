"""The second control structure, beyond the paper: an integral sliding mode on a stiffness-scaled rate demand.

Why eq (22) fails on the rig (docs/REPRODUCTION.md, section 4): its velocity term cancels the chambers'
compression k_h v, k_h = beta (A_i^2 + A_o^2) / V_i ~ 223 k_e, and any lateness d of it leaves k_h d dv/dt
uncancelled, a lag T = k_h d / k_e on the sliding dynamics (8.1 s with the 35 ms valve). This structure keeps
only a fraction lambda_v of that term. The rest of the compression is then left to the loop: with the load
spring carrying the force (v ~ F'/k_e), the valve's rate demand r gives

    (1 + (1 - lambda_v) k_h / k_e) F' + lambda_v (k_h / k_e) d F'' = g r,

so scaling r by g = 1 + (1 - lambda_v) k_h / k_e (k_e the controller's nominal value) makes F' = r behind a lag
T = lambda_v (k_h / k_e) d / g ~ lambda_v d / (1 - lambda_v): 9 ms instead of 8.1 s at lambda_v = 0.2.

The rate demand is r = F_d' - gamma(sigma) - K_s s on the integral sliding variable s = sigma + z, z integrating
gamma(sigma) and taking every jump of F_d (a change faster than F_d_rate_max, where F_d' is not fed forward).
Then s = 0 is the ideal motion sigma' = -gamma(sigma) itself, so there is no reaching phase, and K_s s corrects
what the plant's gain (k_e, beta, the valve) does to it. s starts at 0; after a step from rest s = 0 again, and s
keeps its memory of a disturbance. A slower change (a ramp, a sine) is fed forward and left to s, which integrates
what the plant's lags make of it: on a ramp sigma settles at 0. With F_d_rate_max = 0 z takes every change, and a
ramp at R N/s is followed by gamma(sigma) alone: sigma settles at -R phi / K_sigma within the layer. Wind-up: while u is
saturated z is not integrated, nor while |s| >= s_max and the integral would drive s further out: s_max is the
plant-gain correction the structure is designed for, and a limit the controller cannot see (a spool travel stop)
would otherwise let s grow without bound. r is low-passed (n_f stages of time constant T_f) before the valve:
the scaled demand has gain g ~ 180 and would otherwise excite the hydraulic mode.
"""
from typing import NamedTuple

from .law import Command, gamma, velocity_term, xi
from .parameters import ControllerParameters


def hydraulic_stiffness(p: ControllerParameters) -> float:
    """k_h [N/m] as the controller's model has it: the velocity term of eq (22), (A_i^2 + A_o^2) v, over C."""
    return (p.A_i ** 2 + p.A_o ** 2) * p.beta / p.V_i


def rate_scale(p: ControllerParameters, k_e: float = None) -> float:
    """g = 1 + (1 - lambda_v) k_h / k_e [1]: the valve flow per unit of force rate against the compliant load,
    with the controller's nominal k_e or the k_e [N/m] given (structure 3's estimate)."""
    return 1.0 + (1.0 - p.lambda_v) * hydraulic_stiffness(p) / (p.k_e if k_e is None else k_e)


def valve_command(p: ControllerParameters, sigma: float, r_f: float, v: float, p_i: float, p_o: float, a: float,
                  k_e: float = None) -> Command:
    """The command of structures 2 and 3: lambda_v of eq (22)'s velocity term and the filtered rate demand r_f
    [N/s] scaled by g (rate_scale, with k_e), over k_sp xi; sigma [N] is the sliding variable it reports."""
    velocity = p.lambda_v * velocity_term(p, v, a)
    rate = p.V_i / p.beta * rate_scale(p, k_e) * r_f
    k = p.k_sp * xi(p, p_i, p_o, extending=velocity + rate >= 0.0)
    u_c, u_n = velocity / k, rate / k
    u = min(max(u_c + u_n, -p.u_max), p.u_max)
    return Command(u, u_c, u_n, sigma, k / p.k_sp)


def low_pass(T: float, previous, h: float, value: float) -> float:
    """One backward-Euler step of the first-order low-pass of time constant T [s] over h [s]; the value itself
    at the first sample (previous None) or without a filter."""
    lag = T + h
    return value if previous is None or lag == 0.0 else (T * previous + h * value) / lag


def low_pass_stages(p: ControllerParameters, previous, h: float, value: float) -> tuple:
    """The states of the n_f first-order stages of T_f in series (low_pass each) after one step, the last one the
    filter's output; previous None at the first sample."""
    states = []
    for n in range(p.n_f):
        value = low_pass(p.T_f, None if previous is None else previous[n], h, value)
        states.append(value)
    return tuple(states)


class _Sample(NamedTuple):
    command: Command
    s: float            # the integral sliding variable at this sample [N]
    r_f: tuple          # the states of the low-pass on the rate demand (low_pass_stages), the last its output [N/s]
    saturated: bool     # |u_c + u_n| > u_max


def held(p: ControllerParameters, sample: _Sample, g: float) -> bool:
    """Conditional integration: z is not integrated while u is saturated, nor while |s| >= s_max and the
    integral g = gamma(...) would drive s further out, so s does not wind up on a demand the plant cannot meet
    (a limit the controller cannot see); a jump of sigma (a load that stiffens) moves s but leaves z alone."""
    return sample.saturated or (p.s_max > 0.0 and abs(sample.s) >= p.s_max and sample.s * g > 0.0)


class IntegralSlidingMode:
    """The structure's memory: z of s = sigma + z, the filtered rate demand, the last reference and step.

    command(...) is a function of the inputs and this memory and changes nothing (the FMU may ask for it several
    times a sample); advance(h, ...) takes the sample's inputs into the memory, over the step h [s] that follows.
    """

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.z = None            # [N]; None until the first sample, where s is set to 0
        self.r_f = None          # the states of the low-pass on the rate demand [N/s] at the last sample
        self.F_d = None          # the reference at the last sample [N]
        self.h = 0.0             # the step since the last sample [s]

    def _evaluate(self, F, F_d, v, p_i, p_o, a):
        p = self.p
        sigma = F - F_d
        change = 0.0 if self.F_d is None else F_d - self.F_d
        # a jump of F_d (faster than F_d_rate_max) is taken by z, so s does not jump; a slower change is fed
        # forward as a rate and left to s, so the integral action works on ramps and sines too
        jump = self.h == 0.0 or abs(change) > p.F_d_rate_max * self.h
        s = 0.0 if self.z is None else sigma + self.z + (change if jump else 0.0)
        r = (0.0 if jump else change / self.h) - gamma(p, sigma) - p.K_s * s
        r_f = low_pass_stages(p, self.r_f, self.h, r)
        c = valve_command(p, sigma, r_f[-1], v, p_i, p_o, a)
        return _Sample(c, s, r_f, abs(c.u_c + c.u_n) > p.u_max)

    def command(self, F: float, F_d: float, v: float, p_i: float, p_o: float, a: float = 0.0) -> Command:
        """u from the measured F [N], the reference F_d [N], v [m/s], p_i, p_o [Pa] and the acceleration estimate
        a [m/s2] of the T_lead option; the memory is not changed."""
        return self._evaluate(F, F_d, v, p_i, p_o, a).command

    def advance(self, h: float, F: float, F_d: float, v: float, p_i: float, p_o: float, a: float = 0.0) -> None:
        """Close the sample of these inputs (those command() was given at t_k): integrate z over the step h [s]
        that follows and keep the filter's state and the reference. This is what changes the memory."""
        p, sigma = self.p, F - F_d
        sample = self._evaluate(F, F_d, v, p_i, p_o, a)
        g = gamma(p, sigma)
        self.z = sample.s - sigma + (0.0 if held(p, sample, g) else h * g)
        self.r_f, self.F_d, self.h = sample.r_f, F_d, h
