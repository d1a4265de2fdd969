"""The plant model against hand-worked values and a tight-tolerance DOP853 reference; the FMU against the model."""
import math

import numpy as np
import pytest

from hydraulic_vsc.analysis import accuracy
from hydraulic_vsc.master import FMU
from hydraulic_vsc.plant import HydraulicActuator, PlantParameters, derivatives, signed_root

P = PlantParameters()


def test_derivatives_by_hand():
    # x_sp = 1e-5 m (extension), p_i = 10 MPa, p_o = 8 MPa, v = 0.01 m/s, x = 1 mm
    y = (1e-3, 0.01, 10e6, 8e6, 1e-5)
    g = 0.61 * 2.75e-2 * math.sqrt(2 / 847)
    q_i = g * 1e-5 * math.sqrt(P.p_s - 10e6)
    q_o = g * 1e-5 * math.sqrt(8e6)
    dx, dv, dp_i, dp_o, dx_sp = derivatives(P, y, u=0.5)
    assert dx == 0.01
    assert dv == pytest.approx((6.33e-4 * 2e6 - 1000 * 0.01 - 75e3 * 1e-3) / 12, rel=1e-12)
    # the regularisation changes sqrt(dp) by (dp_lam/dp)^2/4 < 1e-5 relative at these pressure drops
    assert dp_i == pytest.approx(689e6 / 0.33e-4 * (q_i - 6.33e-4 * 0.01), rel=1e-6)
    assert dp_o == pytest.approx(689e6 / 0.33e-4 * (-q_o + 6.33e-4 * 0.01), rel=1e-6)
    assert dx_sp == pytest.approx((12e-5 * 0.5 - 1e-5) / 0.035, rel=1e-12)


def test_retraction_and_reversed_flow():
    # retraction: oil leaves the inlet chamber to return, supply fills the outlet chamber
    _, _, dp_i, dp_o, _ = derivatives(P, (0, 0, 10e6, 8e6, -1e-5), 0.0)
    assert dp_i < 0 and dp_o > 0
    # a chamber above supply pressure pushes oil back into the supply: the flow reverses
    _, _, dp_i, _, _ = derivatives(P, (0, 0, P.p_s + 1e6, 8e6, 1e-5), 0.0)
    assert dp_i < 0
    assert signed_root(-4e6, 1e4) == pytest.approx(-2000, rel=2e-6)  # (dp_lam/dp)^2/4 = 1.6e-6
    assert signed_root(0.0, 1e4) == 0.0


def test_hydraulic_mode_frequency():
    # linearise the model numerically at rest: the oscillatory pair is the ~188 Hz mode of Table 1
    y0 = np.array([0, 0, P.p_s / 2, P.p_s / 2, 0.0])
    eps = np.array([1e-7, 1e-5, 1.0, 1.0, 1e-9])
    J = np.column_stack([(np.array(derivatives(P, y0 + e, 0.0)) - np.array(derivatives(P, y0 - e, 0.0))) / (2 * e[i])
                         for i, e in enumerate(np.diag(eps))])
    f = np.abs(np.linalg.eigvals(J).imag).max() / (2 * math.pi)
    k_h = P.beta * (P.A_i ** 2 / P.V_i + P.A_o ** 2 / P.V_o)
    assert f == pytest.approx(math.sqrt((k_h + P.k_e) / P.m_a - (P.d / (2 * P.m_a)) ** 2) / (2 * math.pi), rel=1e-3)
    assert 180 < f < 195


@pytest.mark.parametrize("valve_dynamics", [True, False])
@pytest.mark.parametrize("h", [0.003, 0.0005])
def test_accuracy_against_reference(h, valve_dynamics):
    n = int(round(0.6 / h))
    us = accuracy.commands(h, n)
    err = accuracy.errors(accuracy.run_model(us, h, valve_dynamics), accuracy.reference(us, h, valve_dynamics),
                          valve_dynamics)
    assert err.max() < 1e-3, err


def test_fmu_matches_model(fmu_dir):
    """The FMU wrapper adds nothing: stepping it gives the module's numbers."""
    h, us = 0.003, accuracy.commands(0.003, 100, seed=2)
    fmu = FMU(fmu_dir / "HydraulicActuator.fmu", "plant")
    fmu.instantiate(0.0, 1.0)
    try:
        fmu.set(["tolerance"], [1e-6])
        fmu.call("enterInitializationMode")
        fmu.call("exitInitializationMode")
        names = ["F", "x", "v", "p_i", "p_o", "x_sp"]
        read, write, step = fmu.reader(names), fmu.writer(["u"]), fmu.stepper()
        rows = [read()]
        for k, u in enumerate(us):
            write([u])
            step(k * h, h)
            rows.append(read())
    finally:
        fmu.free()
    assert np.array_equal(np.array(rows), accuracy.run_model(us, h, True))


def test_invalid_parameters_are_named():
    for name, value in (("beta", 0.0), ("V_i", 0.0), ("m_a", -1.0), ("rho", math.nan), ("p_s", math.inf)):
        with pytest.raises(ValueError, match=name):
            HydraulicActuator(PlantParameters(**{name: value}))


def test_blow_up_is_an_error_not_nan():
    m = HydraulicActuator(P)
    m.set_command(math.nan)
    with pytest.raises(ArithmeticError):
        m.advance(0.003)


def test_the_benchmarks_rk4_design_meets_the_bar_with_12_substeps():
    """The benchmark's other integrator design, fixed-step RK4, against the same DOP853 reference."""
    from hydraulic_vsc import bench
    us = accuracy.commands(0.003, 50)
    ref = accuracy.reference(us, 0.003, True)
    assert accuracy.errors(bench.rk4_model(12)(us, 0.003, True), ref, True).max() < 1e-3
    assert accuracy.errors(bench.rk4_model(3)(us, 0.003, True), ref, True).max() > 1e-3


def test_a_stretched_chamber_cavitates_instead_of_going_below_vacuum():
    """The piston moving at 1 m/s against a closed valve stretches a chamber: without the floor its gauge
    pressure falls to about -1.4 MPa, below vacuum; with p_cav = -0.1 MPa it stops there (within the
    integrator's overshoot of one substep, measured 1.4 kPa)."""
    def lowest(p_cav):
        m = HydraulicActuator(PlantParameters(p_cav=p_cav), v0=1.0, valve_dynamics=False)
        m.set_command(0.0)
        low = math.inf
        for _ in range(3000):
            m.advance(1e-4)
            low = min(low, m.outputs["p_i"], m.outputs["p_o"])
        return low
    assert lowest(-1e12) < -1e6
    assert -1e5 - 3e3 < lowest(-1e5) < 0


@pytest.mark.parametrize("u", [10.0, -10.0])
@pytest.mark.parametrize("valve_dynamics", [True, False])
def test_saturation_for_seconds_stays_finite_and_physical(u, valve_dynamics):
    m = HydraulicActuator(P, valve_dynamics=valve_dynamics)
    m.set_command(u)
    for _ in range(1000):   # 3 s at the valve's end stop
        m.advance(0.003)
        o = m.outputs
        assert all(math.isfinite(v) for v in o.values())
        assert P.p_cav - 3e3 < min(o["p_i"], o["p_o"]) and max(o["p_i"], o["p_o"]) < 1.01 * P.p_s
    assert abs(o["F"] - P.k_e * o["x"]) < 0.01 * abs(o["F"])   # at rest against the spring


def test_spool_travel_limit_and_a_stuck_spool():
    """k_sp u within +-x_sp_max; a stuck spool does not move, with or without valve dynamics."""
    from hydraulic_vsc.plant import spool_target
    p = PlantParameters(x_sp_max=1e-4)
    assert spool_target(p, 0.5) == pytest.approx(0.5 * 12e-5) and spool_target(p, 2.0) == 1e-4
    assert spool_target(p, -3.0) == -1e-4
    y = (0.0, 0.0, 9e6, 9e6, 2e-5)
    assert derivatives(p, y, 2.0)[4] == pytest.approx((1e-4 - 2e-5) / p.tau)
    assert derivatives(p, y, 2.0, stuck=True)[4] == 0.0
    static = HydraulicActuator(PlantParameters(x_sp_max=1e-4), valve_dynamics=False)
    static.set_command(5.0)
    assert static.y[4] == 1e-4
    static.stuck = True
    static.set_command(-5.0)
    static.advance(0.003)
    assert static.y[4] == 1e-4


@pytest.mark.parametrize("valve_dynamics", [True, False])
def test_a_command_alone_gives_a_retune_at_every_commands_numbers(valve_dynamics):
    """set_command keeps the right-hand side and only moves the spool's target: the states and outputs are those
    of a model retuned (its right-hand side built anew) at every command, to the bit, through the valve's limits
    and a stuck spool; a parameter changed is taken in by retune, not by a command."""
    quick, rebuilt = (HydraulicActuator(PlantParameters(), valve_dynamics=valve_dynamics) for _ in range(2))
    for k in range(400):
        u = 3.0 * math.sin(0.05 * k)
        for m in (quick, rebuilt):
            if k in (150, 200):
                m.stuck = k == 150
            m.set_command(u)
        rebuilt.retune()
        quick.advance(0.003)
        rebuilt.advance(0.003)
        assert (quick.y, quick.outputs) == (rebuilt.y, rebuilt.outputs), k
    before = quick._rhs.derivatives(*quick.y)
    quick.params.p_s *= 0.6
    quick.set_command(quick.u)
    assert quick._rhs.derivatives(*quick.y) == before
    quick.retune()
    assert quick._rhs.derivatives(*quick.y) == derivatives(quick.params, quick.y, quick.u, valve_dynamics)
    assert quick._rhs.derivatives(*quick.y) != before
