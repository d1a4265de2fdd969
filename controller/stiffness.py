"""An on-line estimate of the load stiffness k_e from the force against the piston position (structure 3).

The load carries the force: F = k_e (x - x_e) + d v + m_a a. An exponentially weighted least-squares fit of F
against x with an intercept (x_e is not known, and an integrated velocity has an unknown start) gives k_e as the
weighted covariance of F and x over the variance of x. What guards it:
- F, x and v are low-passed first (time constant T_k), the same filter for F and x, so the fit sees the
  slow relation; the mass term m_a a of the hydraulic and mechanical modes is filtered out with the noise.
- The fit is updated only while the piston moves (|v filtered| > v_min): at rest F and x carry no information
  on k_e, and noise or a velocity offset would otherwise pull the fit. The memory (time constant T_e) is spent
  only while moving, so an estimate learnt on the last step is kept through a long rest.
- No estimate is taken before x has varied enough (its weighted standard deviation above x_min): until
  then, and after a reset, the last estimate stands, the nominal k_e at start (the safe fallback).
- A residual of the fit above e_reset (the force off the line by more than a fit of this memory explains) is
  a load that changed: the memory is dropped and the fit starts again on the new load's data, the last
  estimate standing until it has enough.
- The estimate is bounded to [k_e_min, k_e_max].
- The load's damper: d v grows with x during a step and would bias a fit of F against x alone (by about d v / F,
  14 % at k_e x0.3 on the nominal rig); v is a second regressor, F = k x + c v + b, and only k is used. The mass
  term m_a a is left to the filter (about 1 % of F on the paper's step).
"""
from .parameters import ControllerParameters


COLLINEAR = 0.9   # x and v this correlated (rho^2) leave the slope to x alone: the 2 x 2 fit is ill-posed


class StiffnessEstimator:
    """The fit's memory. estimate is the current k_e [N/m]; advance(h, F, x, v) takes one sample in."""

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.fitted = None             # [N/m]: the last estimate the data gave, None before the first
        self.damping = 0.0             # the fit's coefficient of v [N.s/m] (the damper's part)
        self.filtered = None           # (F [N], x [m], v [m/s]) low-passed
        self.n = 0.0                   # the weight of the memory (samples, forgotten at T_e)
        self.mean = [0.0, 0.0, 0.0]    # of x, v, F
        self.c = [0.0] * 5             # weighted sums about the means: xx, xv, vv, xF, vF
        self.resets = 0                # how many times the memory was dropped
        self.residual = 0.0            # filtered F less the fit's prediction at the last sample [N]

    @property
    def estimate(self) -> float:
        """k_e [N/m]: the last fitted value, the controller's nominal k_e until there is one."""
        return self.p.k_e if self.fitted is None else self.fitted

    def informed(self) -> bool:
        """Whether the memory holds enough motion for a fit: the weighted std of x above x_min."""
        return self.n > 0.0 and self.c[0] > self.n * self.p.x_min ** 2

    def _filter(self, h, F, x, v):
        T = self.p.T_k
        if self.filtered is None or T == 0.0:
            return F, x, v
        return tuple((T * y + h * u) / (T + h) for y, u in zip(self.filtered, (F, x, v)))   # backward Euler

    def _slopes(self):
        """(k [N/m], c [N.s/m]) of the least-squares fit F = k x + c v + b over the memory; c = 0 when x and v
        are too nearly collinear for two slopes."""
        xx, xv, vv, xF, vF = self.c
        det = xx * vv - xv * xv
        if det <= (1.0 - COLLINEAR) * xx * vv:
            return xF / xx, 0.0
        return (xF * vv - vF * xv) / det, (vF * xx - xF * xv) / det

    def advance(self, h: float, F: float, x: float, v: float) -> bool:
        """Take the sample (F [N], x [m], v [m/s]) in, over the step h [s] that follows; True when the memory
        was dropped at it (a load change)."""
        p = self.p
        F_f, x_f, v_f = self.filtered = self._filter(h, F, x, v)
        dropped = False
        if self.informed():
            mx, mv, mF = self.mean
            self.residual = F_f - mF - self.estimate * (x_f - mx) - self.damping * (v_f - mv)
            if abs(self.residual) > p.e_reset:
                self.n, self.c = 0.0, [0.0] * 5
                self.resets += 1
                dropped = True
        if abs(v_f) > p.v_min:
            # exponentially weighted least squares, kept as means and sums about them (West's update)
            forget = p.T_e / (p.T_e + h)
            self.n = forget * self.n + 1.0
            before = [y - m for y, m in zip((x_f, v_f, F_f), self.mean)]
            self.mean = [m + d / self.n for m, d in zip(self.mean, before)]
            after = [y - m for y, m in zip((x_f, v_f, F_f), self.mean)]
            pairs = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2))
            self.c = [forget * c + before[i] * after[j] for c, (i, j) in zip(self.c, pairs)]
            if self.informed():
                k, self.damping = self._slopes()
                self.fitted = min(max(k, p.k_e_min), p.k_e_max)
        return dropped
