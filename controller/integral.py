"""The second control structure, beyond the paper: an integral sliding mode on a stiffness-scaled rate demand.

Why eq (22) fails on the rig (docs/REPRODUCTION.md, section 4): its velocity term cancels the chambers'
compression k_h v, k_h = beta (A_i^2 + A_o^2) / V_i ~ 223 k_e, and any lateness d of it leaves k_h d dv/dt
uncancelled, a lag T = k_h d / k_e on the sliding dynamics (8.1 s with the 35 ms valve). This structure keeps
only a fraction lambda_v of that term. The rest of the compression is then left to the loop: with the load
spring carrying the force (v ~ F'/k_e), the valve's rate demand r gives

    (1 + (1 - lambda_v) k_h / k_e) F' + lambda_v (k_h / k_e) d F'' = g r,

so scaling r by g = 1 + (1 - lambda_v) k_h / k_e (k_e the controller's nominal value) makes F' = r behind a lag
T = lambda_v (k_h / k_e) d / g ~ lambda_v d / (1 - lambda_v): 9 ms instead of 8.1 s at lambda_v = 0.2.

The rate demand is r = -gamma(sigma) - K_s s on the integral sliding variable s = sigma + z, z integrating
gamma(sigma): s = 0 is the ideal motion sigma' = -gamma(sigma) itself, so there is no reaching phase, and
K_s s corrects what the plant's gain (k_e, beta, the valve) does to it. s starts at 0; z takes every change
of F_d, so s does not jump with the reference (after a step from rest s = 0 again) and keeps its memory of a
disturbance. While u is saturated z is not integrated (no wind-up). r is low-passed (time constant T_f) before the
valve: the scaled demand has gain g ~ 180 and would otherwise excite the 188 Hz hydraulic mode.
"""
from .law import Command, gamma, xi
from .parameters import ControllerParameters


def hydraulic_stiffness(p: ControllerParameters) -> float:
    """k_h [N/m] as the controller's model has it: the velocity term of eq (22), (A_i^2 + A_o^2) v, over C."""
    return (p.A_i ** 2 + p.A_o ** 2) * p.beta / p.V_i


def rate_scale(p: ControllerParameters) -> float:
    """g = 1 + (1 - lambda_v) k_h / k_e [1]: the valve flow per unit of force rate against the compliant load."""
    return 1.0 + (1.0 - p.lambda_v) * hydraulic_stiffness(p) / p.k_e


class IntegralSlidingMode:
    """The structure's memory: z of s = sigma + z, the filtered rate demand, the last reference and step.

    command() is a function of the inputs and this memory (the FMU may ask for it several times a sample);
    advance(h) closes the sample last commanded, before the step of length h [s] is taken.
    """

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.z = None            # [N]; None until the first sample, where s is set to 0
        self.r_f = None          # the low-passed rate demand [N/s] at the last sample
        self.F_d = None          # the reference at the last sample [N]
        self.h = 0.0             # the step since the last sample [s]
        self.last = None         # (sigma, s, r_f, F_d, saturated) of the last command, for advance()

    def command(self, F: float, F_d: float, v: float, p_i: float, p_o: float, a: float = 0.0) -> Command:
        p = self.p
        sigma = F - F_d
        z = -sigma if self.z is None else self.z + (F_d - self.F_d)
        s = sigma + z
        r = -gamma(p, sigma) - p.K_s * s
        lag = p.T_f + self.h
        r_f = r if self.r_f is None or lag == 0.0 else (p.T_f * self.r_f + self.h * r) / lag   # backward Euler
        velocity = p.lambda_v * (p.A_i ** 2 + p.A_o ** 2) * (v + p.T_lead * a)
        rate = p.V_i / p.beta * rate_scale(p) * r_f
        k = p.k_sp * xi(p, p_i, p_o, extending=velocity + rate >= 0.0)
        u_c, u_n = velocity / k, rate / k
        u = min(max(u_c + u_n, -p.u_max), p.u_max)
        self.last = (sigma, s, r_f, F_d, abs(u_c + u_n) > p.u_max)
        return Command(u, u_c, u_n, sigma, k / p.k_sp)

    def advance(self, h: float) -> None:
        """The sample last commanded is over: integrate z over the step h and keep the filter's state."""
        sigma, s, r_f, F_d, saturated = self.last
        # saturated: z is not integrated (conditional integration), so s does not wind up on a demand the
        # valve cannot meet
        self.z = s - sigma if saturated else s - sigma + h * gamma(self.p, sigma)
        self.r_f, self.F_d, self.h = r_f, F_d, h
