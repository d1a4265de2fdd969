"""The rig's sensors (plant.sensor): quantisation and encoder velocity worked by hand, the noise's statistics,
and its repeatability."""
import math

import numpy as np
import pytest

from hydraulic_vsc.plant import Sensor, SensorParameters, quantise


@pytest.mark.parametrize("value,q,expected", [(0.74, 0.5, 0.5), (0.75, 0.5, 1.0), (-0.75, 0.5, -1.0),
                                              (1.26, 0.25, 1.25), (3.3, 0.0, 3.3), (0.0, 1.0, 0.0)])
def test_quantise_by_hand(value, q, expected):
    assert quantise(value, q) == pytest.approx(expected, abs=1e-15)


def test_encoder_velocity_is_the_difference_of_quantised_positions():
    s = Sensor(SensorParameters(q_x=1e-3, v_from_x=True))
    assert s.measure(10.0, 0.0104, 9.9)[1:] == (pytest.approx(0.010), 0.0)   # no earlier sample: v_m = 0
    s.advance(0.0104, 0.003)
    F_m, x_m, v_m = s.measure(10.0, 0.0136, 9.9)      # encoder: 10 mm, then 14 mm
    assert F_m == 10.0 and x_m == pytest.approx(0.014) and v_m == pytest.approx(0.004 / 0.003)
    s.advance(0.0136, 0.003)
    assert s.measure(0.0, 0.0139, 0.0)[2] == pytest.approx(0.0)             # within one count: no motion


def test_noise_has_its_standard_deviation_and_no_bias():
    s = Sensor(SensorParameters(noise_F=5.0, noise_v=0.01, seed=3))
    draws = []
    for _ in range(20000):
        F_m, _, v_m = s.measure(100.0, 0.0, 0.2)
        draws.append((F_m - 100.0, v_m - 0.2))
        s.advance(0.0, 0.003)
    e = np.array(draws)
    # the sample std of 20000 normal draws is within 2 % of sigma with probability > 0.999 (se 0.5 %)
    assert np.std(e[:, 0]) == pytest.approx(5.0, rel=0.02) and np.std(e[:, 1]) == pytest.approx(0.01, rel=0.02)
    assert abs(np.mean(e[:, 0])) < 4 * 5.0 / math.sqrt(len(e))
    assert abs(np.corrcoef(e[:, 0], e[:, 1])[0, 1]) < 0.03                  # independent draws


def run(params, n=50):
    s = Sensor(params)
    out = []
    for k in range(n):
        out.append(s.measure(100.0 + k, 0.001 * k, 0.1))
        s.advance(0.001 * k, 0.003)
    return out


def test_the_same_seed_repeats_and_another_does_not():
    assert run(SensorParameters(noise_F=1.0, seed=5)) == run(SensorParameters(noise_F=1.0, seed=5))
    assert run(SensorParameters(noise_F=1.0, seed=5)) != run(SensorParameters(noise_F=1.0, seed=6))


def test_turning_velocity_noise_on_leaves_the_force_noise_as_it_was():
    a = run(SensorParameters(noise_F=1.0, seed=5))
    b = run(SensorParameters(noise_F=1.0, noise_v=0.5, seed=5))
    assert [x[0] for x in a] == [x[0] for x in b] and [x[2] for x in a] != [x[2] for x in b]


@pytest.mark.parametrize("field,value,message", [("noise_F", -1.0, "noise_F must be >= 0"),
                                                 ("q_x", float("nan"), "q_x must be finite"),
                                                 ("v_from_x", 1, "v_from_x must be true or false")])
def test_bad_parameters_are_named(field, value, message):
    with pytest.raises(ValueError, match=message):
        Sensor(SensorParameters(**{field: value}))
