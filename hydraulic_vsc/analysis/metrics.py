"""Step-response metrics of a force-control run, computed from the recorded signals after the reference step.

sigma is F - F_d from the recorded force and reference, not a controller's output: under jacobi coupling a
controller's sigma lags a step, and a swapped-in controller may not expose one.
All times are measured from the step time t_0 (the first sample where F_d differs from its initial value);
sigma_0 is sigma = F - F_d at t_0 and the step is dF_d = F_d(end) - F_d(before t_0). "The last second" is
the window [t_end - window, t_end], clipped to the span after the step.

reaching_time_s       first time sigma reaches the surface: sigma changes sign (linear interpolation
                      between samples); None if it never does
band_time_s           first time |sigma| <= 5 % of |sigma_0|; None if never
rise_time_s           time from F crossing 10 % to crossing 90 % of the way from F(t_0) to F_d(end)
overshoot_pct         largest excursion of F beyond F_d(end), in % of |dF_d|; 0 if F never passes it
steady_state_error_N  mean |F - F_d| over the last second
chattering_rms_N      RMS of the ripple of sigma over the last second: sigma minus its least-squares
                      parabola, with its spectrum below CUTOFF_HZ removed. A constant offset
                      (steady_state_error_N), a transient still creeping towards the reference, or a slow
                      oscillation that has not settled is not chattering; chattering is the fast switching
                      about the surface (tens of Hz up to the exchange rate's Nyquist frequency)
chattering_freq_Hz    dominant frequency of that ripple (peak of its Hann-windowed spectrum, refined by a
                      parabola through the three bins around it); None when the ripple is below
                      1e-6 |dF_d| (no chattering to speak of)
control_activity      total variation of u from the sample before the step to the end, per second of the
                      span after the step [1/s]: sum |u_k - u_(k-1)| / (t_end - t_0)
"""
import math

import numpy as np

from ..master import CosimError

NAMES = ("reaching_time_s", "band_time_s", "rise_time_s", "overshoot_pct", "steady_state_error_N",
         "chattering_rms_N", "chattering_freq_Hz", "control_activity")
BAND = 0.05
QUIET = 1e-6
CUTOFF_HZ = 5.0


def _first_crossing(t, y, level):
    """First time y reaches `level` from below (linear interpolation), or None."""
    above = np.flatnonzero(y >= level)
    if not len(above):
        return None
    k = above[0]
    if k == 0 or y[k] == y[k - 1]:
        return float(t[k])
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level - y[k - 1]) / (y[k] - y[k - 1]))


def step_index(F_d):
    changed = F_d != F_d[0]
    k = changed.argmax()   # the first change (argmax of Booleans: the first True), 0 if none
    if not changed[k]:
        raise CosimError("the reference F_d never changes: the step metrics need a reference step")
    return k


def highpass_sections(cutoff, fs):
    """A 4th-order Butterworth high-pass as two biquads [(b, a), ...] by the bilinear transform. Written
    here because importing scipy.signal costs a second, more than a whole run."""
    warped = 2 * fs * math.tan(math.pi * cutoff / fs)
    sections, gain = [], 1.0
    for k in (0, 1):   # one pole of each conjugate pair of the analog prototype, high-pass transformed
        pole = warped / complex(math.cos(math.pi * (2 * k + 5) / 8), math.sin(math.pi * (2 * k + 5) / 8))
        z = (2 * fs + pole) / (2 * fs - pole)
        a = (1.0, -2 * z.real, abs(z) ** 2)
        sections.append([(1.0, -2.0, 1.0), a])
        gain *= (a[0] - a[1] + a[2]) / 4.0   # unit gain at the Nyquist frequency, z = -1
    sections[0][0] = tuple(gain * b for b in sections[0][0])
    return sections


def _filter(sections, x):
    """The sections applied in turn to the list x, each started at rest for x's first value (a high-pass
    passes no constant, so x - x[0] starts at rest)."""
    for (b0, b1, b2), (_, a1, a2) in sections:   # transposed direct form II
        out, s1, s2, x0 = [], 0.0, 0.0, x[0]
        for v in (v - x0 for v in x):
            w = b0 * v + s1
            s1, s2 = b1 * v - a1 * w + s2, b2 * v - a2 * w
            out.append(w)
        x = out
    return x


def ripple(t, y):
    """The part of y (uniformly sampled on t) faster than CUTOFF_HZ: y minus its least-squares parabola,
    high-passed forwards and backwards (zero phase) after an odd extension of 1/CUTOFF_HZ at each end."""
    rest = y - np.polyval(np.polyfit(t - t[0], y, 2), t - t[0])
    fs = 1.0 / (t[1] - t[0])
    pad = min(len(y) - 1, int(fs / CUTOFF_HZ))
    if pad < 3 or CUTOFF_HZ >= fs / 2:
        return rest
    x = np.concatenate([2 * rest[0] - rest[pad:0:-1], rest, 2 * rest[-1] - rest[-2:-pad - 2:-1]])
    sections = highpass_sections(CUTOFF_HZ, fs)
    x = _filter(sections, _filter(sections, x.tolist())[::-1])[::-1]
    return np.array(x[pad:pad + len(y)])


def dominant_frequency(t, y):
    """Frequency [Hz] of the largest peak of y's Hann-windowed spectrum (y uniformly sampled), or None."""
    n = len(y)
    if n < 4:
        return None
    spectrum = np.abs(np.fft.rfft(y * np.hanning(n)))
    k = 1 + int(np.argmax(spectrum[1:]))
    shift = 0.0
    if 1 <= k < len(spectrum) - 1:   # the Hann window makes the peak's log-magnitude close to a parabola
        a, b, c = np.log(spectrum[k - 1:k + 2] + 1e-300)
        if a - 2 * b + c < 0:
            shift = 0.5 * (a - c) / (a - 2 * b + c)
    return float((k + shift) / (n * (t[1] - t[0])))


def compute(t, F, F_d, u, window=1.0):
    """The metrics of NAMES as a dict of floats (None where undefined), from 1-D arrays on one time grid."""
    t, F, F_d, u = (np.asarray(a, dtype=float) for a in (t, F, F_d, u))
    for name, a in (("F", F), ("F_d", F_d), ("u", u)):
        if a.shape != t.shape:
            raise CosimError(f"metrics: {name} has {a.size} samples, time has {t.size}")
        if not np.isfinite(a).all():
            raise CosimError(f"metrics: {name} is not finite everywhere")
    sigma = F - F_d
    k0 = step_index(F_d)
    t0, target, before = t[k0], F_d[-1], F_d[0]
    dF = target - before
    ts, Fs, ss = t[k0:] - t0, F[k0:], sigma[k0:]
    if len(ts) < 2:
        raise CosimError("metrics: the run ends at the reference step")
    s0 = ss[0]
    direction = math.copysign(1.0, dF)

    reach = _first_crossing(ts, -np.sign(s0) * ss, 0.0) if s0 != 0 else 0.0
    band = _first_crossing(ts, -np.abs(ss), -BAND * abs(s0))
    progress = (Fs - Fs[0]) / (target - Fs[0]) if target != Fs[0] else np.ones_like(Fs)
    t10, t90 = _first_crossing(ts, progress, 0.1), _first_crossing(ts, progress, 0.9)
    last = ts >= ts[-1] - window
    rip = ripple(ts[last], ss[last])
    rms = float(np.sqrt(np.mean(rip ** 2)))
    return {
        "reaching_time_s": reach,
        "band_time_s": band,
        "rise_time_s": t90 - t10 if t10 is not None and t90 is not None else None,
        "overshoot_pct": max(0.0, float(np.max(direction * (Fs - target)) / abs(dF) * 100.0)),
        "steady_state_error_N": float(np.mean(np.abs(ss[last]))),
        "chattering_rms_N": rms,
        "chattering_freq_Hz": dominant_frequency(ts[last], rip) if rms > QUIET * abs(dF) else None,
        "control_activity": float(np.sum(np.abs(np.diff(u[k0 - 1:]))) / ts[-1]),
    }


def after_fault(t, F, F_d, onset):
    """How a run copes with a fault that starts at `onset` [s]: {"fault_peak_N": the largest |F - F_d| from
    onset on, "recovery_time_s": the time from onset until |F - F_d| is back within BAND of the reference
    step for good (0 if it never leaves; None if it is outside at the end of the run)}."""
    t, F, F_d = (np.asarray(a, dtype=float) for a in (t, F, F_d))
    k = int(np.searchsorted(t, onset - 1e-9))
    if k >= len(t):
        raise CosimError(f"metrics: the fault at t = {onset:g} s is after the run's end")
    error = np.abs(F[k:] - F_d[k:])
    band = BAND * abs(F_d[-1] - F_d[0])
    outside = np.flatnonzero(error > band)
    if not len(outside):
        recovery = 0.0
    elif outside[-1] == len(error) - 1:
        recovery = None
    else:
        recovery = float(t[k + outside[-1] + 1] - t[k])
    return {"fault_peak_N": float(error.max()), "recovery_time_s": recovery}


# The project's FMUs' names for the signals the metrics read.
SIGNALS = {"F": "plant.F", "F_d": "controller.F_d", "u": "controller.u"}
FORCES = ("plant.F", "controller.F")   # the force as the plant gives it, or as the controller receives it


def force_column(results):
    """The first of FORCES recorded in N (or without a declared unit): a swapped-in plant may give kN."""
    for name in FORCES:
        if name in results.columns and results.units.get(name) in (None, "N"):
            return name
    raise CosimError(f"metrics need the force in N: none of {', '.join(FORCES)} is recorded in N")


def applies(results):
    """Whether the run recorded what the metrics read: a force in N, the reference F_d and the command u
    (a system of other FMUs has none of them, and no metrics)."""
    return any(name in results.columns and results.units.get(name) in (None, "N") for name in FORCES) and \
        all(SIGNALS[k] in results.columns for k in ("F_d", "u"))


def of_results(results, window=1.0, signals=None):
    """compute() on a run's Results, reading the columns named in `signals` (default SIGNALS, with the
    force from force_column)."""
    names = {**SIGNALS, **(signals or {})}
    if "F" not in (signals or {}):
        names["F"] = force_column(results)
    missing = [names[k] for k in ("F", "F_d", "u") if names[k] not in results.columns]
    if missing:
        raise CosimError(f"metrics need the recorded signal(s) {', '.join(missing)}")
    return compute(results.time, results[names["F"]], results[names["F_d"]], results[names["u"]], window)
