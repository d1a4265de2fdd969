"""How a step response rings after it first reaches the reference: what overshoot alone does not show.

undershoot_N        the largest excursion of F back short of F_d(end) after F first reaches it [N] (0: none)
settling_time_s     from the step until |F - F_d(end)| stays within SETTLE of the step for good [s]; None if
                    it is outside at the end of the run
ring_Hz, ring_zeta  the frequency and damping ratio of the ringing, from the extrema after the first crossing,
                    from the largest on while above QUIET of the step: d, the mean log decrement per half period
                    (least squares of ln|e_k| against k), gives zeta = d / sqrt(pi^2 + d^2); None with fewer
                    than three such extrema
"""
import math

import numpy as np

from .metrics import step_index

SETTLE = 0.01     # 10 N of the paper's 1000 N step: the steady-state error's target
QUIET = 1e-3


def _extrema(t, e):
    """(times, values) of the largest |e| between successive sign changes of e."""
    change = np.flatnonzero(np.diff(np.sign(e)) != 0) + 1
    bounds = [0, *change, len(e)]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        k = a + int(np.argmax(np.abs(e[a:b])))
        out.append((t[k], e[k]))
    return out


def compute(t, F, F_d):
    t, F, F_d = (np.asarray(a, dtype=float) for a in (t, F, F_d))
    k0 = step_index(F_d)
    dF = F_d[-1] - F_d[0]
    ts, e = t[k0:] - t[k0], math.copysign(1.0, dF) * (F[k0:] - F_d[-1])    # e > 0: beyond the reference
    reached = np.flatnonzero(e >= 0.0)
    if not len(reached):
        return {"undershoot_N": 0.0, "settling_time_s": None, "ring_Hz": None, "ring_zeta": None}
    after = e[reached[0]:]
    outside = np.flatnonzero(np.abs(e) > SETTLE * abs(dF))
    settle = 0.0 if not len(outside) else None if outside[-1] == len(e) - 1 else float(ts[outside[-1] + 1])
    peaks = [(tk, ek) for tk, ek in _extrema(ts[reached[0]:], after) if abs(ek) > QUIET * abs(dF)]
    freq = zeta = None
    i = max(range(len(peaks)), key=lambda j: abs(peaks[j][1]), default=0)
    tail = peaks[i:]
    if len(tail) >= 3:
        d = -float(np.polyfit(np.arange(len(tail)), np.log([abs(ek) for _, ek in tail]), 1)[0])
        freq = 0.5 * (len(tail) - 1) / (tail[-1][0] - tail[0][0])
        zeta = d / math.sqrt(math.pi ** 2 + d * d)
    return {"undershoot_N": max(0.0, float(-after.min())), "settling_time_s": settle, "ring_Hz": freq,
            "ring_zeta": zeta}


def of_results(results):
    return compute(results.time, results["plant.F"], results["controller.F_d"])
