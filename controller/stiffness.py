"""An on-line estimate of the load stiffness k_e from the force against the piston position (structure 3).

The load carries the force: F = k_e (x - x_e) + d v + m_a a. An exponentially weighted least-squares fit of F
against x with an intercept (x_e is not known, and an integrated velocity has an unknown start) gives k_e as the
weighted covariance of F and x over the variance of x. What guards it:
- F, x and v are low-passed first (time constant T_k), the same filter for F and x, so the fit sees the
  slow relation; the fast part of the mass term m_a a (the hydraulic mode, near 190 Hz) is filtered out with
  the noise.
- The fit is updated only while the piston moves (|v filtered| > v_min): at rest F and x carry no information
  on k_e, and noise or a velocity offset would otherwise pull the fit. The memory (time constant T_e) is spent
  only while moving, so an estimate learnt on the last step is kept through a long rest.
- No estimate is taken before x has varied enough (its weighted standard deviation above x_min): until
  then, and after a reset, the last estimate stands, the nominal k_e at start (the safe fallback). x_min is
  0.1 mm, 2 % of a 1000 N step's travel on the stiffest load of the range: a stiff load's estimate must come
  early, because until it does g is too large (0.5 mm left a stiff load with a long valve lag 2-3 times too
  much gain for a tenth of a second).
- A slope that is not positive is not a load (on the first samples of a transient, the force rising while the
  piston is pushed back, the fit can give one): it is not taken, and the last estimate stands; a positive one
  is bounded to [k_e_min, k_e_max]. Clamping a negative slope to k_e_min took the largest gain there is.
- A residual of the fit above e_reset (the force off the line by more than a fit of this memory explains) is
  a load that changed: the memory is dropped and the fit starts again on the new load's data. A load that got
  stiffer carries, at the same position, F / F_line of the force the old line gives there: the estimate is
  set to that multiple of itself at once (from a line learnt over at least half its memory), since the old,
  softer estimate would give the valve that much too much gain until the new fit has its x_min of motion. A
  softer load keeps the old estimate meanwhile, the side of less gain.
- The load's damper: d v grows with x during a step and would bias a fit of F against x alone (by about d v / F,
  14 % at k_e x0.3 on the nominal rig); v is a second regressor, F = k x + c v + b, and only k is used.
- The load's mass: m_a a is about 1 % of F on the paper's step, but a fit that learns on the transient after a
  load change (the force and the piston ringing at the new load) sees it large: a fit without it ended 30 % low
  after the rig's x0.2 softening, 1 % off with it. With fit_mass, a (the difference quotient of the low-passed
  v, so it is the same filter's view of the acceleration as F and x are) is a third regressor,
  F = k x + c v + m a + b.
- Regressors too nearly collinear for their slopes are left out from the end (a, then v): the fit falls back to
  fewer slopes.
"""
import math

from .parameters import ControllerParameters


COLLINEAR = 0.9   # x and v this correlated (rho^2) leave the slope to x alone: the 2 x 2 fit is ill-posed
# the same for x, v and a together (1 - the determinant of their correlation matrix). Looser than for two: on
# the transient after a load change, where m_a a matters, the determinant is 0.01-0.07 and the fit of all three
# within a few per cent of the load's k_e, d and m_a (the rig's x0.2 softening), while x and v alone are often
# past COLLINEAR there and a fit of x alone is tens of per cent off
COLLINEAR_A = 0.99
# the pairs of (x, v, a, F) whose weighted sums about the means the memory keeps
PAIRS = tuple((i, j) for i in range(4) for j in range(i, 4))


def _solve(A, b):
    """The solution of the small linear system A y = b (Gaussian elimination with partial pivoting)."""
    n = len(b)
    M = [list(row) + [bi] for row, bi in zip(A, b)]
    for c in range(n):
        r = max(range(c, n), key=lambda i: abs(M[i][c]))
        M[c], M[r] = M[r], M[c]
        for i in range(c + 1, n):
            f = M[i][c] / M[c][c]
            M[i] = [a - f * e for a, e in zip(M[i], M[c])]
    y = [0.0] * n
    for i in reversed(range(n)):
        y[i] = (M[i][n] - sum(M[i][j] * y[j] for j in range(i + 1, n))) / M[i][i]
    return y


def _determinant(A):
    n = len(A)
    if n == 1:
        return A[0][0]
    return sum((-1) ** j * A[0][j] * _determinant([row[:j] + row[j + 1:] for row in A[1:]]) for j in range(n))


class StiffnessEstimator:
    """The fit's memory. estimate is the current k_e [N/m]; advance(h, F, x, v) takes one sample in."""

    def __init__(self, params: ControllerParameters):
        self.p = params
        self.fitted = None             # [N/m]: the last estimate the data gave, None before the first
        self.slopes = [0.0, 0.0, 0.0]  # the fit's coefficients of x, v, a [N/m, N.s/m, kg]
        self.filtered = None           # (F [N], x [m], v [m/s]) low-passed
        self.a = 0.0                   # the low-passed v's rate of change [m/s2]
        self.n = 0.0                   # the weight of the memory (samples, forgotten at T_e)
        self.mean = [0.0] * 4          # of x, v, a, F
        self.c = [0.0] * len(PAIRS)    # weighted sums about the means of the PAIRS of (x, v, a, F)
        self.resets = 0                # how many times the memory was dropped
        self.residual = 0.0            # filtered F less the fit's prediction at the last sample [N]
        self.fitting = False           # the memory has given an estimate since it started
        self.first_fit = False         # its first estimate was taken at the last sample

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

    def _sum(self, i, j):
        return self.c[PAIRS.index((min(i, j), max(i, j)))]

    def _slopes(self):
        """The least-squares slopes [k, c, m] of F = k x + c v + m a + b over the memory (m = 0 without fit_mass):
        with a, v and then x alone while the regressors are too nearly collinear for their slopes (the
        determinant of their correlation matrix at most 1 - COLLINEAR_A with a, 1 - COLLINEAR without)."""
        A = [[self._sum(i, j) for j in range(3)] for i in range(3)]
        for n, limit in ((3, COLLINEAR_A), (2, COLLINEAR))[0 if self.p.fit_mass else 1:]:
            block = [row[:n] for row in A[:n]]
            if _determinant(block) > (1.0 - limit) * math.prod(block[i][i] for i in range(n)):
                return _solve(block, [self._sum(i, 3) for i in range(n)]) + [0.0] * (3 - n)
        return [self._sum(0, 3) / A[0][0], 0.0, 0.0]

    def _drop(self, h, F, x):
        """A load change at the sample (F [N], x [m]): the memory goes. A load now stiffer carries F / static of
        the force the old line gives at this position, and the estimate takes that multiple at once; only from
        a line learnt over at least half its memory (not from the transient after an earlier change)."""
        mx, _, _, mF = self.mean
        static = mF + self.estimate * (x - mx)
        if self.n * h >= 0.5 * self.p.T_e and static != 0.0 and F / static > 1.0:
            self.fitted = min(self.estimate * F / static, self.p.k_e_max)
        self.n, self.c, self.fitting = 0.0, [0.0] * len(PAIRS), False
        self.resets += 1

    def advance(self, h: float, F: float, x: float, v: float) -> bool:
        """Take the sample (F [N], x [m], v [m/s]) in, over the step h [s] that follows; True when the memory
        was dropped at it (a load change)."""
        p = self.p
        v_before = None if self.filtered is None else self.filtered[2]
        F_f, x_f, v_f = self.filtered = self._filter(h, F, x, v)
        self.a = 0.0 if v_before is None or h == 0.0 else (v_f - v_before) / h
        sample = (x_f, v_f, self.a, F_f)
        dropped = self.first_fit = False
        if self.informed():
            mx, mv, ma, mF = self.mean
            _, c, m = self.slopes
            self.residual = F_f - mF - self.estimate * (x_f - mx) - c * (v_f - mv) - m * (self.a - ma)
            if abs(self.residual) > p.e_reset:
                self._drop(h, F, x)
                dropped = True
        if abs(v_f) > p.v_min:
            # exponentially weighted least squares, kept as means and sums about them (West's update)
            forget = p.T_e / (p.T_e + h)
            self.n = forget * self.n + 1.0
            before = [y - m for y, m in zip(sample, self.mean)]
            self.mean = [m + d / self.n for m, d in zip(self.mean, before)]
            after = [y - m for y, m in zip(sample, self.mean)]
            self.c = [forget * c + before[i] * after[j] for c, (i, j) in zip(self.c, PAIRS)]
            if self.informed():
                self.slopes = self._slopes()
                if self.slopes[0] > 0.0:          # a load's stiffness
                    self.first_fit = not self.fitting
                    self.fitting = True
                    self.fitted = min(max(self.slopes[0], p.k_e_min), p.k_e_max)
        return dropped
