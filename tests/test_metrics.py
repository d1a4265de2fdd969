"""The step-response metrics on signals whose answers are known by hand."""
import math

import numpy as np
import pytest

from hydraulic_vsc.analysis import metrics
from hydraulic_vsc.master import CosimError


def grid(h=1e-3, t_end=4.0):
    return np.arange(0.0, t_end + h / 2, h)


def step(t, t0=1.0, final=1000.0, initial=0.0):
    return np.where(t >= t0, final, initial)


def test_a_ramp_that_lands_on_the_reference():
    """F ramps to 1000 N in 0.5 s: reaches at 0.5 s, 5 % band at 0.475 s, 10-90 % in 0.4 s, no error."""
    t = grid()
    F = 1000.0 * np.clip((t - 1.0) / 0.5, 0.0, 1.0)
    u = np.where((t >= 1.0) & (t < 1.5), 2.0, 0.0)   # up 2 at the step and down 2 at 1.5 s
    m = metrics.compute(t, F, step(t), u)
    assert m["reaching_time_s"] == pytest.approx(0.5, abs=1e-9)
    assert m["band_time_s"] == pytest.approx(0.475, abs=1e-9)
    assert m["rise_time_s"] == pytest.approx(0.4, abs=1e-9)
    assert m["overshoot_pct"] == 0.0
    assert m["steady_state_error_N"] == pytest.approx(0.0, abs=1e-9)
    assert m["chattering_rms_N"] == pytest.approx(0.0, abs=1e-9)
    assert m["chattering_freq_Hz"] is None
    assert m["control_activity"] == pytest.approx(4.0 / 3.0)   # total variation 4 over the 3 s after the step


def test_the_crossing_is_interpolated_between_samples():
    t = grid(h=0.01)
    F = np.where(t >= 1.0, 1000.0 * (t - 1.0) / 0.333, 0.0)   # crosses 1000 N between samples, at 0.333 s
    m = metrics.compute(t, F, step(t), np.zeros_like(t))
    assert m["reaching_time_s"] == pytest.approx(0.333, abs=1e-9)


def test_ripple_offset_and_frequency():
    """In the last second sigma = 5 + 30 sin(2 pi f t): the offset is steady-state error, not chattering.

    mean |a + b sin| over whole periods is (2/pi) (sqrt(b^2 - a^2) + a asin(a/b)) for |a| < b.
    """
    t = grid(h=0.003, t_end=6.0)
    for f in (40.0, 37.3):
        F = step(t) + np.where(t >= 2.0, 5.0 + 30.0 * np.sin(2 * np.pi * f * t), 0.0)
        m = metrics.compute(t, F, step(t), np.zeros_like(t))
        a, b = 5.0, 30.0
        assert m["steady_state_error_N"] == pytest.approx(
            2 / math.pi * (math.sqrt(b * b - a * a) + a * math.asin(a / b)), rel=0.01)
        # over 37.3 periods the partial period and the window's edges leave about 1 % (measured 0.96 %)
        assert m["chattering_rms_N"] == pytest.approx(b / math.sqrt(2), rel=0.015)
        assert m["chattering_freq_Hz"] == pytest.approx(f, abs=0.2)   # the raw bin spacing is 1 Hz


def test_a_slow_drift_is_not_chattering():
    t = grid()
    F = step(t) + np.where(t >= 1.0, 20.0 * (t - 1.0), 0.0)
    m = metrics.compute(t, F, step(t), np.zeros_like(t))
    assert m["chattering_rms_N"] == pytest.approx(0.0, abs=1e-6)
    assert m["steady_state_error_N"] == pytest.approx(20.0 * 2.5, rel=1e-3)   # mean over t = 3..4 s
    F = step(t) + np.where(t >= 1.0, 300.0 * np.exp(-(t - 1.0) / 1.5), 0.0)   # a slow tail, tau 1.5 s
    # the tail is still about 80 N in the last second; what the parabola leaves leaks over the spectrum
    # (measured 0.027 N), far below the 1 N the report counts as chattering
    assert metrics.compute(t, F, step(t), np.zeros_like(t))["chattering_rms_N"] < 0.05
    F = step(t) + np.where(t >= 1.0, 50.0 * np.sin(2 * np.pi * 1.4 * t), 0.0)   # unsettled, 1.4 Hz
    assert metrics.compute(t, F, step(t), np.zeros_like(t))["chattering_rms_N"] < 0.02 * 50 / math.sqrt(2)


def test_overshoot_of_a_second_order_step_response():
    """Damping zeta: overshoot = 100 exp(-zeta pi / sqrt(1 - zeta^2)) %."""
    zeta, wn = 0.5, 20.0
    t = grid(h=1e-4)
    s = np.clip(t - 1.0, 0.0, None)
    wd = wn * math.sqrt(1 - zeta ** 2)
    F = np.where(t >= 1.0, 1000.0 * (1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta * wn / wd * np.sin(wd * s))),
                 0.0)
    m = metrics.compute(t, F, step(t), np.zeros_like(t))
    assert m["overshoot_pct"] == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), abs=1e-3)
    assert m["reaching_time_s"] == pytest.approx((math.pi - math.acos(zeta)) / wd, abs=1e-4)


def test_a_downward_step_is_measured_the_same_way():
    t = grid()
    F = 1000.0 - 1000.0 * np.clip((t - 1.0) / 0.5, 0.0, 1.0)
    m = metrics.compute(t, F, step(t, final=0.0, initial=1000.0), np.zeros_like(t))
    assert m["reaching_time_s"] == pytest.approx(0.5, abs=1e-9)
    assert m["rise_time_s"] == pytest.approx(0.4, abs=1e-9)


def test_never_reaching_gives_none_not_a_number():
    t = grid()
    F = 500.0 * np.clip(t - 1.0, 0.0, 1.0)
    m = metrics.compute(t, F, step(t), np.zeros_like(t))
    assert m["reaching_time_s"] is None and m["band_time_s"] is None and m["rise_time_s"] is None


@pytest.mark.parametrize("F_d, F, message", [
    (np.zeros(5), np.zeros(5), "never changes"),
    (np.array([0, 1, 1, 1, 1.0]), np.array([0, 0, np.nan, 0, 0]), "F is not finite"),
    (np.array([0, 1, 1, 1, 1.0]), np.zeros(4), "F has 4 samples"),
])
def test_bad_signals_are_refused_by_name(F_d, F, message):
    with pytest.raises(CosimError, match=message):
        metrics.compute(np.arange(5.0), F, F_d, np.zeros(5))


def test_the_highpass_is_a_4th_order_butterworth():
    """Its gain against the analog Butterworth |H| = 1 / sqrt(1 + (f_c/f)^8), with the bilinear transform's
    frequency warping: f -> tan(pi f / fs), worked by hand at 1.4, 5 and 40 Hz."""
    fs, fc = 1 / 0.003, metrics.CUTOFF_HZ
    sections = metrics.highpass_sections(fc, fs)
    for f in (1.4, 5.0, 40.0):
        z = np.exp(2j * np.pi * f / fs)
        H = np.prod([(b[0] + b[1] / z + b[2] / z ** 2) / (a[0] + a[1] / z + a[2] / z ** 2) for b, a in sections])
        ratio = math.tan(math.pi * fc / fs) / math.tan(math.pi * f / fs)
        assert abs(H) == pytest.approx(1 / math.sqrt(1 + ratio ** 8), rel=1e-9)


def test_after_fault_by_hand():
    """sigma = F - F_d: 0 until the fault at 1 s, a 200 N dip, back within 5 % of the 1000 N step at 1.3 s."""
    from hydraulic_vsc.analysis.metrics import after_fault
    t = np.round(np.arange(0, 2.0001, 0.1), 10)
    F_d = np.where(t >= 0.2, 1000.0, 0.0)
    F = F_d.copy()
    F[(t >= 1.0) & (t < 1.3)] = [800.0, 900.0, 940.0]
    out = after_fault(t, F, F_d, 1.0)
    assert out["fault_peak_N"] == 200.0 and out["recovery_time_s"] == pytest.approx(0.3)
    assert after_fault(t, F_d, F_d, 1.0) == {"fault_peak_N": 0.0, "recovery_time_s": 0.0}
    F[-1] = 900.0
    assert after_fault(t, F, F_d, 1.0)["recovery_time_s"] is None       # outside the band at the end
    with pytest.raises(CosimError, match="after the run's end"):
        after_fault(t, F, F_d, 5.0)
