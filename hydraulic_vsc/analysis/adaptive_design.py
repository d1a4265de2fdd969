"""Section 10's worked numbers for structure 3 (controller/adaptive.py): the design argument, the noise floor of
its feedback worked by hand, and the phase margins of its linear loop at the corners of the rig's range."""
import dataclasses
import math

from ..controller import hydraulic_stiffness, rate_scale
from ..controller.adaptive import reference_frequency
from ..plant import PlantParameters
from .beyond_loop import loop
from .metrics import CUTOFF_HZ
from .reporting import fmt

NOMINAL = PlantParameters()
NOISE_F, NOISE_V = 5.0, 1e-3        # RigSensor's noise in the noise studies [N, m/s]
CORNERS = [(k, tau) for k in (0.4, 2.5) for tau in (0.015, 0.07)]   # robustness-rig's k_e factors, tau [s]


def feedback(p):
    """(c1 [1/s], c0 [1/s2]) of the feedback within the layer, r = -c1 e - c0 (integral of e): c1 = K_sigma/phi +
    K_s, c0 = (K_sigma/phi) K_s."""
    a = p.K_sigma / p.phi
    return a + p.K_s, a * p.K_s


def noise_floor(p, h, lag):
    """(force noise part, velocity noise part) [N RMS] of what RigSensor's white noise makes the plant's force do
    above the chatter metric's CUTOFF_HZ, by hand: with g right the plant is F' = r behind the lag `lag` [s], so
    n (the force noise, two-sided spectral density NOISE_F^2 h) reaches F through T = (c1 s + c0)/(s^2 + c1 s + c0),
    and above the crossover |T|^2 ~ c1^2 / (w^2 (1 + lag^2 w^2)); integrated from w0 = 2 pi CUTOFF_HZ,
    var = NOISE_F^2 (h/pi) c1^2 [1/w0 - lag (pi/2 - atan(lag w0))]. The velocity noise enters as the flow
    lambda_v (A_i^2 + A_o^2) v_n, which against the load's compliance is a force rate lambda_v k_e v_n, the same
    integral without c1."""
    c1, _ = feedback(p)
    w0 = 2 * math.pi * CUTOFF_HZ
    tail = 1.0 / w0 - lag * (math.pi / 2 - math.atan(lag * w0))
    force = NOISE_F * c1 * math.sqrt(h / math.pi * tail)
    velocity = NOISE_V * p.lambda_v * NOMINAL.k_e * math.sqrt(h / math.pi * tail)
    return force, velocity


def margins(p, h):
    """[(corner text, crossover [rad/s], phase margin [deg])] of structure 3's linear loop within the layer with
    the estimate converged (g of the plant's k_e): beyond_loop.loop at robustness-rig's corners of k_e and tau."""
    out = []
    for factor, tau in [(1.0, NOMINAL.tau)] + CORNERS:
        k_e = factor * NOMINAL.k_e
        wc, pm = loop(dataclasses.replace(p, k_e=k_e), k_e, tau, h)
        out.append((f"k_e x{factor:g}, tau {tau * 1e3:g} ms", wc, pm))
    return out


def design_text(p, p2, h):
    """The design of structure 3 with its numbers; p its parameters, p2 structure 2's (rig-targets)."""
    w = reference_frequency(p)
    c1, c0 = feedback(p)
    c1_2, _ = feedback(p2)
    k_h = hydraulic_stiffness(p)
    g_soft, g_stiff = (rate_scale(p, f * NOMINAL.k_e) for f in (0.4, 2.5))
    overshoot = 100 * math.exp(-math.pi * p.zeta_ref / math.sqrt(1 - p.zeta_ref ** 2))
    return [
        "Section 9 ends where structure 2 does: its rate scale g = 1 + (1 - lambda_v) k_h/k_e uses the "
        "controller's nominal k_e, so the plant's gain is k_e/k_e,nominal, and the feedback K_s s must be fast "
        "enough to correct a gain error within the step; a fast feedback passes the force sensor's noise to the "
        "valve, and a stiffer load (more gain) costs the phase margin. Structure 3 (`controller.structure = 3`, "
        "`controller/adaptive.py`, the estimator in `controller/stiffness.py`) removes the gain error instead of "
        "correcting it:",
        f"- **An on-line estimate of k_e** sets g. From k_e x0.4 to x2.5 g runs from {g_soft:.4g} to "
        f"{g_stiff:.4g} (k_h = {k_h:.4g} N/m); with the estimate the plant's gain is about 1 whatever the load. The "
        "estimate is an exponentially weighted least-squares fit of the force against the position, the "
        f"velocity and the acceleration, F = k x + c v + m a + b (`fit_mass`; the mass term is the limits' third "
        f"point), on signals low-passed by T_k = {fmt(p.T_k * 1e3)} ms, with a memory of "
        f"T_e = {fmt(p.T_e)} s spent only while the piston moves (low-passed |v| > v_min = {fmt(p.v_min * 1e3)} mm/s). "
        "The position is the input x when one is connected (`x_input`), otherwise the integral of the measured "
        "velocity (the default: only F, F_d, v, p_i, p_o need to be connected). The intercept b takes the "
        "unknown start of the integrated position and the load's x_e; the velocity regressor takes the damper, "
        "which a fit of F against x alone reads as a softer load (d v / F, 14 % at k_e x0.3 on the paper's step). "
        f"No estimate before the position's weighted spread exceeds x_min = {fmt(p.x_min * 1e3)} mm: until then, "
        f"and at rest, the nominal k_e = {fmt(p.k_e)} N/m (or the last estimate) stands, the safe fallback. x_min "
        "is small because a stiff load's estimate must come early: until it does, g holds the nominal k_e and "
        "gives a load three times stiffer three times the gain (0.5 mm left the stiff, long-lag draws of the "
        "wide range crossing F_d up to 0.67 s late). A slope that is not positive is never taken (the first "
        "samples of a transient can give one; clamped, it would be k_e_min, the largest gain there is). A "
        f"residual of the fit above e_reset = {fmt(p.e_reset)} N is a load that changed: the memory is dropped "
        "and relearnt; a load that got stiffer carries F/F_line of the force the old line gives at that "
        "position, and the estimate takes that multiple at once (the old, softer estimate would give the valve "
        "that much too much gain until the new fit has its motion); a softer load keeps the old estimate "
        f"meanwhile, the side of less gain. The estimate is bounded to [{fmt(p.k_e_min)}, {fmt(p.k_e_max)}] N/m. "
        "When the first estimate comes, s is set to 0: what the integral learnt correcting the nominal k_e's "
        "gain is wrong for the estimate's. The outputs `k_e_hat`, `F_r` and `x_hat` show what it believes.",
        f"- **A reference model of the step**, second order with damping zeta_ref = {fmt(p.zeta_ref)} "
        f"({overshoot:.1f} % overshoot) and omega = {w:.3g} rad/s, so that it first reaches F_d T_ref = "
        f"{fmt(p.T_ref)} s after the step (omega sqrt(1 - zeta^2) T_ref = pi - acos zeta). Its rate is fed "
        f"forward {fmt(p.T_ff * 1e3)} ms ahead (F_r' + T_ff F_r''), for the valve's lateness: with g right the "
        "force follows F_r without feedback. The model is noise-free, so the step's speed no longer needs a fast "
        "feedback.",
        f"- **Structure 2's integral sliding mode on the deviation** e = F - F_r (s = e + z, z' = gamma(e), "
        f"r = F_r' - gamma(e) - K_s s) with K_sigma = {fmt(p.K_sigma)} N/s, phi = {fmt(p.phi)} N, K_s = "
        f"{fmt(p.K_s)} 1/s: within the layer r = -c1 e - c0 (integral of e) with c1 = K_sigma/phi + K_s = "
        f"{c1:.3g} 1/s (structure 2: {c1_2:.3g} 1/s) and c0 = {c0:.3g} 1/s2. The feedback only corrects what the "
        "estimate and the lead leave, so it is about a third of structure 2's, and so is the noise it passes. The rate "
        f"demand is low-passed by n_f = {p.n_f} first-order stages of T_f = {fmt(p.T_f * 1e3)} ms: the noise it "
        "passes excites the hydraulic mode (110-190 Hz over the beta range, near the 167 Hz Nyquist frequency "
        "of the 3 ms step), which jacobi's extra step of delay turns from damped to amplified; two stages "
        "attenuate it as the square of one, for the phase one stage of twice T_f costs at the crossover "
        "(one stage of 8 ms: 7 of the 100 noisy jacobi draws chattered above 1 N, median 0.31 N).",
        "- **A load that changes**: when the estimator drops its memory the model restarts from the measured "
        f"force, at rest, s from 0, and returns to F_d critically damped with T_back = {fmt(p.T_back * 1e3)} ms, "
        "fed forward with the lead like the step (without it a 70 ms valve lag overshot the way back by most of "
        "the change and rang for a second).", ""]
