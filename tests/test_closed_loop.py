"""The closed loop of the two FMUs in the master, against the reaching-time formula of eq (16)."""
import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.analysis import metrics


def reaching_time(fmu_dir, h):
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.05, "initial": 0.0, "final": 1000.0}}
    res = api.run(sc, set={"plant.valve_dynamics": False, "controller.K_sigma": 2000.0}, step=h,
                  stop_time=0.75, build_dir=fmu_dir)
    return metrics.of_results(res)["reaching_time_s"]


def test_ideal_limit_reaches_the_surface_at_eq16(fmu_dir):
    """Static valve, exchange step h -> 0: sigma-dot = -K_sigma, so T_r = |sigma0| / K_sigma = 0.5 s.

    The sampled loop converges to it at first order in h (measured: T_r = 0.5117 s at 0.1 ms and
    0.5234 s at 0.2 ms), so the Richardson extrapolation 2 T(h) - T(2h) is the continuous-time value.
    """
    t1, t2 = reaching_time(fmu_dir, 1e-4), reaching_time(fmu_dir, 2e-4)
    assert 0.5 < t1 < t2 < 0.55
    assert (t2 - 0.5) / (t1 - 0.5) == pytest.approx(2.0, rel=0.1)     # first order
    assert 2 * t1 - t2 == pytest.approx(0.5, abs=0.002)


def test_baseline_at_3ms_is_bounded_and_moves_towards_the_reference(fmu_dir):
    res = api.run(build_dir=fmu_dir)
    F = res["plant.F"]
    assert np.all(np.isfinite(F)) and np.all(F[res["time"] < 5] == 0)
    assert 500 < F[-1] < 2000
