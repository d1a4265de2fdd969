"""The third control structure, beyond the paper: structure 2's integral sliding mode around a reference model,
with the rate scale g set by an on-line estimate of the load stiffness (controller.stiffness).

Why: structure 2 scales its rate demand by g = 1 + (1 - lambda_v) k_h / k_e with the controller's nominal k_e,
so the plant's gain is k_e / k_e,nominal and the feedback K_s s must correct it; a load twice as stiff doubles
the loop gain (and costs the phase margin), and the feedback must be fast enough to correct a gain error within
the step, which makes it pass the force sensor's noise to the valve (crossover about 5 Hz). Here:
- g uses the estimate k_e_hat, so the plant's gain is close to 1 whatever the load: the loop's crossover no longer
  moves with k_e, and the feedback needs no margin for a gain error;
- the step's shape comes from a noise-free reference model F_r (second order, damping zeta_ref, first reaching a
  step's final value at T_ref), fed forward as its rate T_ff ahead, F_r' + T_ff F_r'' (T_ff: the valve's
  nominal lateness): with g right the force follows F_r without feedback, so the feedback gains can be a
  fraction of structure 2's, and the noise they pass with them;
- the sliding variable is structure 2's integral one on the deviation from the model, e = F - F_r:
  s = e + z, z' = gamma(e), rate demand r = F_r' - gamma(e) - K_s s, low-passed (n_f stages of T_f) and scaled
  by g;
- when the estimate first comes from the data (the fit has seen x_min of motion), s is set to 0: until then g
  held the nominal k_e, and what the integral z learnt correcting that gain is wrong for the estimate's g (on a
  stiff load with a long valve lag it held the force back, crossing F_d up to 0.2 s late).
When the estimator finds that the load changed (a large residual of its fit), the model restarts from the
measured force, at rest, and s from 0, and returns to F_d critically damped (time constant T_back), with the
lead: the way back is the model's, fed forward, not the feedback's (without the lead a 70 ms valve overshoots
the way back by most of the change).
The model starts at the first sample's measured force. The paper's sigma = F - F_d stays the output sigma.
"""
import math

from .integral import _Sample, held, low_pass_stages, valve_command
from .law import Command, gamma
from .parameters import ControllerParameters
from .stiffness import StiffnessEstimator


def reference_frequency(p: ControllerParameters) -> float:
    """omega [rad/s] of the reference model whose step response first reaches its final value at T_ref:
    omega sqrt(1 - zeta^2) T_ref = pi - acos(zeta)."""
    return (math.pi - math.acos(p.zeta_ref)) / (p.T_ref * math.sqrt(1.0 - p.zeta_ref ** 2))


class ReferenceModel:
    """F_r'' = omega^2 (F_d - F_r) - 2 zeta omega F_r', F_d held over each step (backward Euler): omega and
    zeta_ref of T_ref after a change of F_d; critically damped, omega = 1/T_back, after a restart."""

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.F_r = None          # [N]; None until the first sample, where it starts at the measured force
        self.rate = 0.0          # F_r' [N/s]
        self.F_d = None          # the reference of the last step [N]
        self.back = False        # on the way back after a restart

    def shape(self):
        """(omega [rad/s], zeta [1]) the model follows now."""
        return (1.0 / self.p.T_back, 1.0) if self.back else (reference_frequency(self.p), self.p.zeta_ref)

    def acceleration(self, F_d: float) -> float:
        """F_r'' [N/s2] at this sample, towards F_d [N]."""
        w, zeta = self.shape()
        return w * w * (F_d - self.F_r) - 2.0 * zeta * w * self.rate

    def restart(self, F: float) -> None:
        self.F_r, self.rate, self.back = F, 0.0, True

    def advance(self, h: float, F_d: float) -> None:
        if self.F_d is not None and F_d != self.F_d:
            self.back = False
        w, zeta = self.shape()
        self.rate = (self.rate + h * w * w * (F_d - self.F_r)) / (1.0 + 2.0 * zeta * w * h + (w * h) ** 2)
        self.F_r += h * self.rate
        self.F_d = F_d


class AdaptiveSlidingMode:
    """Structure 3's memory: the reference model, the estimator, z of s = e + z and the filtered rate demand.
    command(...) changes nothing; advance(h, ...) takes the sample into the memory."""

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.reference = ReferenceModel(params)
        self.estimator = StiffnessEstimator(params)
        self.z = None            # [N]
        self.r_f = None          # the states of the low-pass on the rate demand [N/s]
        self.h = 0.0             # the step since the last sample [s]

    def reference_of(self, F: float, F_d: float):
        """(F_r [N], the rate fed forward F_r' + T_ff F_r'' [N/s]) at this sample: of the model's state, or of the
        measured F at rest at the first sample."""
        m = self.reference
        if m.F_r is None:
            return F, self.p.T_ff * reference_frequency(self.p) ** 2 * (F_d - F)
        return m.F_r, m.rate + self.p.T_ff * m.acceleration(F_d)

    def _evaluate(self, F, F_d, v, p_i, p_o, a):
        p = self.p
        F_r, rate = self.reference_of(F, F_d)
        e = F - F_r
        s = 0.0 if self.z is None else e + self.z
        r_f = low_pass_stages(p, self.r_f, self.h, rate - gamma(p, e) - p.K_s * s)
        c = valve_command(p, F - F_d, r_f[-1], v, p_i, p_o, a, self.estimator.estimate)
        return _Sample(c, s, r_f, abs(c.u_c + c.u_n) > p.u_max)

    def command(self, F: float, F_d: float, v: float, p_i: float, p_o: float, a: float = 0.0) -> Command:
        """u from the measured F [N], the reference F_d [N], v [m/s], p_i, p_o [Pa] and the acceleration estimate
        a [m/s2] of the T_lead option; the memory is not changed."""
        return self._evaluate(F, F_d, v, p_i, p_o, a).command

    def advance(self, h: float, F: float, F_d: float, v: float, x: float, p_i: float, p_o: float,
                a: float = 0.0) -> None:
        """Close the sample of these inputs (x [m] the position the estimator uses: ForceController.position):
        integrate z, the estimator and the reference model over the step h [s] that follows."""
        p = self.p
        sample = self._evaluate(F, F_d, v, p_i, p_o, a)
        F_r, _ = self.reference_of(F, F_d)
        self.reference.F_r = F_r
        e = F - F_r
        g = gamma(p, e)
        self.z = sample.s - e + (0.0 if held(p, sample, g) else h * g)
        if self.estimator.advance(h, F, x, v) and p.restart:
            self.reference.restart(F)          # a load change: back to F_d along the model, s from 0
            self.z = 0.0
        elif self.estimator.first_fit:
            self.z = -e                        # the integral corrected the gain the estimate now corrects
        self.reference.advance(h, F_d)
        self.r_f, self.h = sample.r_f, h
