"""The paper's four design targets on its step test (section 3 and the figures), as met or missed by a run.

The paper asks for a reaching time of about 0.5 s (taken as 0.4 .. 0.6 s), under 10 % overshoot, under 10 N of
steady-state error and no chattering (taken as a ripple under 1 N RMS), on F_d 0 -> 1000 N at 3 ms. The
paper's own law, eq (22), misses them on its rig; the shipped scenario RIG_TARGETS meets them. This is the
project's one definition of the targets: the run summary, and every section of the report that scores runs.
"""
import numpy as np

RIG_TARGETS = "rig-targets"

# metric: (low, high, how the bound reads); a metric meets its target when low <= value < high
# (reaching time: low <= value <= high)
TARGETS = {"reaching_time_s": (0.4, 0.6, "0.4-0.6 s"),
           "overshoot_pct": (None, 10.0, "< 10 %"),
           "steady_state_error_N": (None, 10.0, "< 10 N"),
           "chattering_rms_N": (None, 1.0, "< 1 N")}
TEXT = ("reaching time 0.4-0.6 s (the paper's 'about 0.5 s'), overshoot < 10 %, steady-state error < 10 N, "
        "chattering RMS < 1 N (the paper's 'without chattering')")


def met(metric, value):
    """Whether one metric's value meets its target; None (e.g. a surface never reached) misses it."""
    low, high, _ = TARGETS[metric]
    if value is None:
        return False
    if metric == "reaching_time_s":
        return low <= value <= high
    return value < high


def excess(metric, value):
    """How far a value misses its target, relative to the bound it misses (0 when met; 10 when undefined)."""
    low, high, _ = TARGETS[metric]
    if value is None or isinstance(value, str):
        return 10.0
    if low is not None and value < low:
        return (low - value) / low
    return max(0.0, value / high - 1.0)


def is_step_test(F_d):
    """Whether a run's reference F_d [N] (samples) is the paper's kind of test, a single step, to which the
    targets apply (not a ramp, a sine or a staircase)."""
    F_d = np.asarray(F_d, dtype=float)
    return len(F_d) > 1 and int(np.count_nonzero(np.diff(F_d))) == 1


def missed(values):
    """The metrics of TARGETS that `values` (a metrics dict) misses, in TARGETS' order."""
    return [m for m in TARGETS if not met(m, values.get(m))]


def summary_lines(values, scenario=None, F_d=None):
    """The lines that end a run's summary: each target met or missed with its value, and, when any is
    missed, the scenario that meets them all; none when the reference F_d (if given) is not a single step."""
    if F_d is not None and not is_step_test(F_d):
        return []
    parts = []
    for m, (_, _, bound) in TARGETS.items():
        v = values.get(m)
        parts.append(f"{m} {'-' if v is None else f'{v:.4g}'} ({bound}) {'met' if met(m, v) else 'MISSED'}")
    lines = ["targets: " + "; ".join(parts)]
    lost = missed(values)
    if lost and scenario != RIG_TARGETS:
        lines.append(f"targets missed: {len(lost)} of {len(TARGETS)}; `hydraulic-vsc run {RIG_TARGETS}` meets all "
                     "four on the rig (the controller's structure 2, README)")
    elif not lost:
        lines.append(f"targets: all {len(TARGETS)} met")
    return lines
