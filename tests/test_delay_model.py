"""The delayed-velocity-term model against a tight ODE solve of the same lag equation, and Table 1's numbers."""
import math

import pytest
from scipy.integrate import solve_ivp

from hydraulic_vsc.analysis import delay_model
from hydraulic_vsc.plant import PlantParameters


@pytest.mark.parametrize("K, T", [(2000.0, 0.33), (500.0, 8.1), (64000.0, 8.1), (1000.0, 0.05)])
def test_constant_law_response_against_the_ode(K, T):
    """T F'' + F' = K sgn(1000 - F) integrated by scipy: the first crossing and the peak."""
    def rhs(t, y):
        return [y[1], (K * (1.0 if y[0] < 1000.0 else -1.0) - y[1]) / T]
    peak = lambda t, y: y[1]
    peak.direction, peak.terminal = -1, True   # stop at the overshoot's peak, before the switching sets in
    cross = lambda t, y: y[0] - 1000.0
    sol = solve_ivp(rhs, (0, 1000.0 / K + 20 * T), [0.0, 0.0], events=[cross, peak], rtol=1e-10, atol=1e-8,
                    max_step=T / 20)
    t_r, overshoot = delay_model.constant_law_response(K, T, 1000.0)
    assert t_r == pytest.approx(sol.t_events[0][0], rel=1e-6)
    first_peak = sol.y_events[1][0][0]
    assert overshoot == pytest.approx((first_peak - 1000.0) / 10.0, rel=1e-5)


def test_table1_lag_times():
    """k_h = 689e6 * 2 * 6.33e-4^2 / 0.33e-4 = 1.673e7 N/m; T = k_h d / 75e3."""
    p = PlantParameters()
    k_h = delay_model.hydraulic_stiffness(p.beta, p.A_i, p.A_o, p.V_i, p.V_o)
    assert k_h == pytest.approx(689e6 * 2 * 6.33e-4 ** 2 / 0.33e-4)
    design = delay_model.effective_lag(k_h, p.k_e, delay_model.delay(0.003, p.tau, "gauss-seidel", False))
    rig = delay_model.effective_lag(k_h, p.k_e, delay_model.delay(0.003, p.tau, "gauss-seidel"))
    assert design == pytest.approx(k_h * 0.0015 / 75e3) and 0.33 < design < 0.34
    assert rig == pytest.approx(k_h * 0.0365 / 75e3) and 8.1 < rig < 8.2
    assert delay_model.constant_law_response(2000.0, 0.0, 1000.0) == (0.5, 0.0)
    assert math.isclose(delay_model.delay(0.003, 0.035, "jacobi", False), 0.0045)
