"""The control law against eq (22) worked by hand, and against the plant's own physics (Proposition 2)."""
import math

import pytest

from hydraulic_vsc.controller import ControllerParameters, Slope, control, gamma, reaching_time, xi
from hydraulic_vsc.plant import PlantParameters, derivatives

G = 0.61 * 2.75e-2 * math.sqrt(2 / 847)
A = 6.33e-4
PS = 2650 * 6894.757293168


def test_eq22_by_hand_rate_form():
    p = ControllerParameters(K_sigma=2000.0)
    cmd = control(p, F=200.0, F_d=1000.0, v=0.01, p_i=10e6, p_o=8e6)
    # sigma < 0 and v > 0: the bracket is positive, so xi takes the extension branch
    xi_ext = A * G * math.sqrt(PS - 10e6) + A * G * math.sqrt(8e6)
    R = (0.33e-4 / 689e6) * 2000.0          # -C gamma with gamma = K_sigma sgn(-800) = -2000 N/s
    assert cmd.sigma == -800.0
    assert cmd.xi == pytest.approx(xi_ext, rel=1e-12)
    assert cmd.u_c == pytest.approx(2 * A * A * 0.01 / (12e-5 * xi_ext), rel=1e-12)
    assert cmd.u_n == pytest.approx(R / (12e-5 * xi_ext), rel=1e-12)
    assert cmd.u == pytest.approx(cmd.u_c + cmd.u_n, rel=1e-15)


def test_retraction_branch_and_printed_form():
    p = ControllerParameters(K_sigma=5e-8, gain_form=2)
    cmd = control(p, F=1500.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    xi_ret = A * G * math.sqrt(10e6) + A * G * math.sqrt(PS - 8e6)
    assert cmd.xi == pytest.approx(xi_ret, rel=1e-12)
    assert cmd.u_n == pytest.approx(-5e-8 / (12e-5 * xi_ret), rel=1e-12)   # R = -gamma, as printed
    assert cmd.u_c == 0.0


@pytest.mark.parametrize("law,extra,expected", [
    (1, {}, -2000.0),
    (2, {"K_p": 2.0}, -2000.0 - 2.0 * 800),
    (3, {"alpha": 0.5}, -2000.0 * math.sqrt(800)),
])
def test_reaching_laws(law, extra, expected):
    assert gamma(ControllerParameters(reaching_law=law, K_sigma=2000.0, **extra), -800.0) == pytest.approx(expected)


@pytest.mark.parametrize("law,extra", [(1, {}), (2, {"K_p": 3.0}), (3, {"alpha": 0.4})])
@pytest.mark.parametrize("sigma,v", [(-800.0, 0.02), (300.0, -0.01), (-50.0, -0.03)])
def test_proposition_2_rate_form_gives_sigma_dot_minus_gamma(law, extra, sigma, v):
    """With a static valve (x_sp = k_sp u), the plant's own dF/dt under eq (22) is -gamma(sigma)."""
    c = ControllerParameters(reaching_law=law, K_sigma=2000.0, u_max=1e9, **extra)
    P = PlantParameters(dp_lam=1e-9)   # the controller assumes the unregularised orifice law
    p_i, p_o = 10e6, 8e6
    F = P.A_i * p_i - P.A_o * p_o
    cmd = control(c, F=F, F_d=F + sigma, v=v, p_i=p_i, p_o=p_o)
    _, _, dp_i, dp_o, _ = derivatives(P, (0.0, v, p_i, p_o, P.k_sp * cmd.u), cmd.u, valve_dynamics=False)
    F_dot = P.A_i * dp_i - P.A_o * dp_o
    assert F_dot == pytest.approx(-gamma(c, -sigma), rel=1e-6)


def test_guard_and_saturation():
    p = ControllerParameters()
    floor = 0.05 * G * 2 * A * math.sqrt(PS / 2)
    # extension with the inlet at supply and the outlet at return: xi would be 0
    assert xi(p, PS, 0.0, extending=True) == pytest.approx(floor)
    assert xi(p, PS + 1e6, -1e5, extending=True) == pytest.approx(floor)  # measurements beyond the rails
    cmd = control(p, F=0.0, F_d=1000.0, v=5.0, p_i=PS, p_o=0.0)
    assert cmd.u == p.u_max and math.isfinite(cmd.u_c)


@pytest.mark.parametrize("kwargs,name", [
    ({"reaching_law": 4}, "reaching_law"), ({"reaching_law": 3, "alpha": 1.5}, "alpha"),
    ({"reaching_law": 3, "alpha": -0.1}, "alpha"), ({"K_sigma": -1.0}, "K_sigma"), ({"beta": 0.0}, "beta"),
    ({"V_i": math.nan}, "V_i"), ({"gain_form": 3}, "gain_form"),
])
def test_invalid_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ControllerParameters(**kwargs).validate()


def test_the_power_law_at_the_ends_of_alpha():
    """alpha = 0 is the constant law; alpha = 1 the proportional approach, gamma = K_sigma sigma, with eq (20)'s
    T_r infinite. Both are accepted."""
    for alpha in (0.0, 1.0):
        ControllerParameters(reaching_law=3, alpha=alpha).validate()
    ends = ControllerParameters(reaching_law=3, alpha=0.0, K_sigma=2000.0)
    assert gamma(ends, -800.0) == gamma(ControllerParameters(reaching_law=1, K_sigma=2000.0), -800.0) == -2000.0
    assert reaching_time(ends, -1000.0) == pytest.approx(0.5, rel=1e-12)
    linear = ControllerParameters(reaching_law=3, alpha=1.0, K_sigma=3.0)
    assert gamma(linear, -800.0) == -2400.0 and reaching_time(linear, -1000.0) == math.inf


@pytest.mark.parametrize("law, extra, expected", [
    (1, {"K_sigma": 2000.0}, 0.5),                                    # 1000 / 2000
    (2, {"K_sigma": 1000.0, "K_p": 2.0}, 0.5 * math.log(3.0)),        # (1/2) ln((1000 + 2000) / 1000)
    (3, {"K_sigma": 100.0, "alpha": 0.5}, math.sqrt(1000.0) / 50.0),  # 1000^0.5 / (100 * 0.5)
])
def test_reaching_time_formulas(law, extra, expected):
    p = ControllerParameters(reaching_law=law, **extra)
    assert reaching_time(p, -1000.0) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("law, extra", [(1, {}), (2, {"K_p": 1.5}), (3, {"alpha": 0.3, "K_sigma": 150.0})])
def test_reaching_time_integrates_the_reaching_law(law, extra):
    """The formulas against scipy integrating d(sigma)/dt = -gamma(sigma) to the surface.

    gamma(|sigma|) continues the motion smoothly through sigma = 0, where the event is located; with
    gamma(sigma) the discontinuity at the surface stalls the solver.
    """
    from scipy.integrate import solve_ivp
    p = ControllerParameters(reaching_law=law, **extra)
    hit = lambda t, s: s[0]
    hit.terminal = True
    sol = solve_ivp(lambda t, s: [-gamma(p, abs(float(s[0])))], (0, 100), [1000.0], events=hit, rtol=1e-10, atol=1e-9)
    assert sol.t_events[0][0] == pytest.approx(reaching_time(p, 1000.0), rel=1e-6)


def test_boundary_layer_and_velocity_lead_by_hand():
    """phi: sgn -> sat(sigma/phi) inside |sigma| < phi; T_lead: the velocity term uses v + T_lead a."""
    p = ControllerParameters(reaching_law=1, K_sigma=2000.0, phi=100.0)
    assert gamma(p, -25.0) == pytest.approx(-500.0) and gamma(p, 250.0) == 2000.0
    assert gamma(ControllerParameters(reaching_law=2, K_sigma=2000.0, K_p=2.0, phi=100.0), 50.0) == \
        pytest.approx(1000.0 + 100.0)
    lead = ControllerParameters(T_lead=0.002)
    base = control(ControllerParameters(), 500.0, 1000.0, 0.011, 9e6, 9e6)
    ahead = control(lead, 500.0, 1000.0, 0.01, 9e6, 9e6, a=0.5)   # 0.01 + 0.002 * 0.5 = 0.011
    assert ahead.u_c == pytest.approx(base.u_c, rel=1e-12) and ahead.u_n == pytest.approx(base.u_n, rel=1e-12)


def test_slope_of_the_last_two_samples():
    s = Slope()
    assert s.value(3.0) == 0.0        # no sample before
    s.advance(1.0, 0.5)
    assert s.value(3.0) == pytest.approx(4.0)
