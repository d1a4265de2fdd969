"""Why the sampled loop is slower than eqs (16), (18), (20): a delayed velocity term acts as a lag on dF/dt.

Eq (22) cancels the chambers' compression by the piston's motion, beta (A_i^2/V_i + A_o^2/V_o) v = k_h v,
with the velocity term u_c. When u_c acts a time d late (the held command over a step, h/2; the valve lag
tau; the extra step of jacobi coupling, h), what is left uncancelled is about k_h d dv/dt. With the load
spring k_e carrying the force (F ~ k_e x, the mass is small), dv/dt = F''/k_e, so the closed loop becomes

    T F'' + F' = -gamma(sigma),    T = k_h d / k_e,

a first-order lag of time constant T on the reaching law. For the constant law from rest,
F(t) = K (t - T (1 - exp(-t/T))) until F reaches the step, and after the switch F' decays to zero with an
overshoot K T (r - ln(1 + r)), r = 1 - exp(-t_r/T).
"""
import math

from scipy.optimize import brentq


def hydraulic_stiffness(beta, A_i, A_o, V_i, V_o):
    """k_h = beta (A_i^2/V_i + A_o^2/V_o) [N/m]."""
    return beta * (A_i ** 2 / V_i + A_o ** 2 / V_o)


def effective_lag(k_h, k_e, delay):
    """T = k_h d / k_e [s] for a velocity term that acts `delay` seconds late."""
    return k_h * delay / k_e


def delay(step, tau, coupling, valve_dynamics=True):
    """The lateness d [s] of the velocity term: h/2 from the held command, tau of the valve, h of jacobi."""
    return step / 2 + (tau if valve_dynamics else 0.0) + (step if coupling == "jacobi" else 0.0)


def constant_law_response(K, T, step):
    """(reaching time [s], overshoot [%]) of T F'' + F' = K sgn(F_d - F) from rest for a step `step` [N]."""
    if T <= 0:
        return step / K, 0.0
    f = lambda t: K * (t - T * (1.0 - math.exp(-t / T))) - step
    t_r = brentq(f, 0.0, step / K + 10 * T)
    r = 1.0 - math.exp(-t_r / T)
    return t_r, 100.0 * K * T * (r - math.log1p(r)) / step
