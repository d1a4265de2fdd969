"""The controller's structure 2 (controller/integral.py): the law worked by hand, the FMU in the master against
a loop written directly on the modules, its behaviour over repeated steps and at start-up, its parameters
checked, eq (22) untouched by them, and the regression tests of issue 11: `rig-targets` meets the four targets
in every case of the issue's table."""
import math

import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.analysis import metrics, ringing, targets
from hydraulic_vsc.controller import ControllerParameters, ForceController, IntegralSlidingMode, xi
from hydraulic_vsc.plant import HydraulicActuator, PlantParameters

A, V, BETA, KSP = 6.33e-4, 0.33e-4, 689e6, 12e-5
DESIGN = dict(structure=2, K_sigma=2100.0, phi=50.0, K_s=15.0, lambda_v=0.2, T_f=0.008, k_e=75e3)


def test_the_law_by_hand_over_three_samples():
    """s = sigma + z starts at 0; z integrates gamma and takes the change of F_d; r = -gamma - K_s s is
    low-passed by backward Euler with the step just taken; u = [lambda (A_i^2 + A_o^2) v + (V_i/beta) g r_f] /
    (k_sp xi), g = 1 + (1 - lambda) k_h / k_e."""
    p = ControllerParameters(**DESIGN)
    law = IntegralSlidingMode(p)
    g = 1 + 0.8 * (2 * A * A * BETA / V) / 75e3
    xi_ext = xi(p, 10e6, 8e6, extending=True)

    c = law.command(F=200.0, F_d=1000.0, v=0.01, p_i=10e6, p_o=8e6)
    r = 2100.0                                       # gamma(-800) = -2100 outside the 50 N layer, s = 0
    assert c.sigma == -800.0 and c.xi == pytest.approx(xi_ext, rel=1e-12)
    assert c.u_c == pytest.approx(0.2 * 2 * A * A * 0.01 / (KSP * xi_ext), rel=1e-12)
    assert c.u_n == pytest.approx(V / BETA * g * r / (KSP * xi_ext), rel=1e-12)
    assert c.u == pytest.approx(c.u_c + c.u_n, rel=1e-15)
    assert law.z is None                             # command() leaves the memory alone
    law.advance(0.003, F=200.0, F_d=1000.0, v=0.01, p_i=10e6, p_o=8e6)   # z = 800 + 0.003 * (-2100) = 793.7

    c = law.command(F=210.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    s = -790.0 + 793.7
    r_f = (0.008 * 2100.0 + 0.003 * (2100.0 - 15.0 * s)) / 0.011
    assert c.u_c == 0.0 and c.u_n == pytest.approx(V / BETA * g * r_f / (KSP * xi_ext), rel=1e-9)
    law.advance(0.003, F=210.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)    # z = 793.7 - 6.3

    c = law.command(F=220.0, F_d=1200.0, v=0.0, p_i=10e6, p_o=8e6)   # a new step: z moves with F_d
    s2 = -980.0 + (787.4 + 200.0)
    r_f2 = (0.008 * r_f + 0.003 * (2100.0 - 15.0 * s2)) / 0.011
    assert c.u_n == pytest.approx(V / BETA * g * r_f2 / (KSP * xi_ext), rel=1e-9)


def test_the_law_by_hand_retracting_with_t_lead():
    """The retracting branch of xi (the bracket below 0) and T_lead's v + T_lead dv/dt, the slope taken by the
    sampled controller from the last two samples of v; command() changes no memory, advance() does."""
    p = ControllerParameters(**{**DESIGN, "T_lead": 0.002})
    law = ForceController(p)
    g = 1 + 0.8 * (2 * A * A * BETA / V) / 75e3
    xi_ret = xi(p, 10e6, 8e6, extending=False)
    first = dict(F=1300.0, F_d=1000.0, v=-0.01, p_i=10e6, p_o=8e6)
    c = law.command(**first)                         # sigma = 300, s = 0, r = -2100, a = 0 at the first sample
    assert c.xi == pytest.approx(xi_ret, rel=1e-12) and xi_ret != pytest.approx(xi(p, 10e6, 8e6, extending=True))
    assert c.u_c == pytest.approx(0.2 * 2 * A * A * -0.01 / (KSP * xi_ret), rel=1e-12)
    assert c.u_n == pytest.approx(V / BETA * g * -2100.0 / (KSP * xi_ret), rel=1e-12)
    assert law.command(**first) == c                 # asked twice: the same, nothing moved
    law.advance(0.003, **first)                      # z = -300 + 0.003 * 2100 = -293.7
    c = law.command(F=1290.0, F_d=1000.0, v=-0.013, p_i=10e6, p_o=8e6)
    a = (-0.013 + 0.01) / 0.003                      # -1 m/s2
    s = 290.0 - 293.7
    r_f = (0.008 * -2100.0 + 0.003 * (-2100.0 - 15.0 * s)) / 0.011
    assert c.u_c == pytest.approx(0.2 * 2 * A * A * (-0.013 + 0.002 * a) / (KSP * xi_ret), rel=1e-9)
    assert c.u_n == pytest.approx(V / BETA * g * r_f / (KSP * xi_ret), rel=1e-9)


def ramp_error(F_d_rate_max, valve_dynamics, R=1000.0, h=0.003, stop=1.5):
    """sigma [N] over the last 0.3 s of a ramp of F_d at R N/s from t = 0 (modules, gauss-seidel)."""
    plant = HydraulicActuator(PlantParameters(), valve_dynamics=valve_dynamics)
    law = ForceController(ControllerParameters(**{**DESIGN, "F_d_rate_max": F_d_rate_max}))
    sigma = []
    for k in range(int(round(stop / h))):
        o = plant.outputs
        y = (o["F"], R * k * h, o["v"], o["p_i"], o["p_o"])
        plant.set_command(law.command(*y).u)
        law.advance(h, *y)
        plant.advance(h)
        sigma.append(o["F"] - R * k * h)
    return np.array(sigma[-100:])


def test_a_ramp_is_fed_forward_and_integrated():
    """A ramp of F_d at 1000 N/s changes F_d by 3 N a sample, under F_d_rate_max: its rate is fed forward and s
    integrates the rest, so sigma settles at 0 (design model and rig). With F_d_rate_max = 0 z takes every change
    and only gamma(sigma) supplies the rate: within the layer sigma settles at -R phi / K_sigma = -23.8 N."""
    for valve_dynamics in (False, True):
        assert np.max(np.abs(ramp_error(2e4, valve_dynamics))) < 0.5
    lagging = ramp_error(0.0, False)
    assert abs(np.mean(lagging) - (-1000.0 * 50.0 / 2100.0)) < 0.5 and np.ptp(lagging) < 1.0


def test_the_integral_is_held_while_the_command_saturates():
    p = ControllerParameters(**{**DESIGN, "u_max": 1e-3})
    law = IntegralSlidingMode(p)
    c = law.command(F=0.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    assert c.u == 1e-3
    law.advance(0.003, F=0.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    assert law.z == 1000.0                           # not 1000 - 0.003 * 2100


def test_z_stops_when_s_reaches_s_max():
    """A plant that does not follow (F stays at 0): z drives s by -6.3 N a sample until |s| >= s_max (16 samples
    to -100.8 N), then holds, so K_s s stays at K_s 100.8 instead of growing with time (0.6 s would take s to
    -1260 N); a jump of sigma away from the limit moves s and leaves z alone."""
    p = ControllerParameters(**{**DESIGN, "s_max": 100.0, "u_max": 1e9})
    law = IntegralSlidingMode(p)
    for _ in range(200):
        law.advance(0.003, F=0.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    assert law.z == pytest.approx(1000.0 - 16 * 6.3, rel=1e-12)
    c = law.command(F=0.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)
    g = 1 + 0.8 * (2 * A * A * BETA / V) / 75e3
    assert c.u_n * KSP * c.xi / (V / BETA * g) == pytest.approx(2100.0 + 15.0 * 100.8, rel=1e-9)
    law.advance(0.003, F=7000.0, F_d=1000.0, v=0.0, p_i=10e6, p_o=8e6)   # s = 6000 - 100.8, gamma > 0: held
    assert law.z == pytest.approx(1000.0 - 16 * 6.3, rel=1e-12)


def direct_loop(h, stop, steps, controller, valve_dynamics=True, jacobi=False):
    """The loop on the plant and controller modules, without FMI; steps: [(time, F_d)] from F_d = 0.

    gauss-seidel: at t_k the controller takes the plant's samples y_k and the plant holds its command over
    [t_k, t_(k+1)). jacobi, from the coupling's definition: at each exchange every FMU's output is read, then
    every FMU steps on the values of that exchange, so what the plant holds over [t_k, t_(k+1)) is the
    controller's output as it stands at t_k, when its inputs are still those of the previous exchange (FMI 2:
    a direct-feedthrough output after doStep is evaluated on the state reached and the inputs last set); the
    plant's u is its start value 0 over the first step."""
    plant = HydraulicActuator(PlantParameters(), valve_dynamics=valve_dynamics)
    law = ForceController(ControllerParameters(**controller))
    F, inputs = [], None       # inputs: the controller's, as set at the previous exchange (jacobi)
    for k in range(int(round(stop / h)) + 1):
        F_d = ([0.0] + [f for t, f in steps if k * h >= t - 1e-12])[-1]
        o = plant.outputs
        y = (o["F"], F_d, o["v"], o["p_i"], o["p_o"])
        F.append(o["F"])
        if not jacobi:
            plant.set_command(law.command(*y).u)
            law.advance(h, *y)
        else:
            # the exchange at t_k: read both outputs (the controller's on its old inputs), then step both
            u = 0.0 if inputs is None else law.command(*inputs).u
            plant.set_command(u)
            law.advance(h, *y)
            inputs = y
        plant.advance(h)
    return np.array(F)


def stepped(steps):
    return {"controller.F_d": {"type": "table", "file": "steps.csv", "interpolation": "hold"}}, \
        "time,value\n0,0\n" + "".join(f"{t},{f}\n" for t, f in steps)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_fmus_in_the_master_equal_the_direct_loop_over_repeated_steps(fmu_dir, tmp_path, coupling):
    """Steps 0 -> 1000 -> 400 N on the rig: the wrapper adds nothing to the law's memory; each step is met like
    the first (no reaching phase, s continuous), and nothing moves before the first (start-up at rest)."""
    steps = [(0.1, 1000.0), (1.0, 400.0)]
    signals, text = stepped(steps)
    (tmp_path / "steps.csv").write_text(text)
    sc = api.load_scenario("rig-targets")
    sc.signals, sc.folder = signals, tmp_path
    res = api.run(sc, stop_time=1.8, coupling=coupling, build_dir=fmu_dir)
    F = direct_loop(0.003, 1.8, steps, DESIGN, jacobi=coupling == "jacobi")
    assert len(F) == len(res["plant.F"]) and np.max(np.abs(F - res["plant.F"])) < 1e-9 * 1000.0
    t = res.time
    assert np.all(F[t < 0.1] == 0.0)
    levels = [0.0] + [f for _, f in steps]
    ends = [t0 for t0, _ in steps[1:]] + [1.8]
    for (t0, level), previous, t1 in zip(steps, levels, ends):
        window, change = F[(t >= t0) & (t < t1)], level - previous
        assert np.max((window - level) * np.sign(change)) < 0.1 * abs(change)    # overshoot < 10 %
        assert abs(window[-1] - level) < 10.0                                    # settled before the next


def test_default_structure_ignores_the_new_parameters(fmu_dir):
    """eq (22) (structure 1, the default) gives the same numbers bit for bit whatever structure 2's values."""
    a = api.run(stop_time=5.5, build_dir=fmu_dir)
    b = api.run(stop_time=5.5, set={"controller.K_s": 3.0, "controller.lambda_v": 0.7, "controller.T_f": 0.1,
                                    "controller.k_e": 1e5, "controller.s_max": 7.0,
                                    "controller.F_d_rate_max": 1.0}, build_dir=fmu_dir)
    # k_e_hat shows the nominal k_e a rate scale would use, which is changed here: every other column is eq (22)'s
    assert all(np.array_equal(a[n], b[n]) for n in a.columns if n != "controller.k_e_hat")


@pytest.mark.parametrize("kwargs,name", [
    ({"structure": 4}, "structure"), ({"structure": 0}, "structure"), ({"lambda_v": 1.5}, "lambda_v"),
    ({"lambda_v": -0.1}, "lambda_v"), ({"T_f": -1e-3}, "T_f"), ({"k_e": 0.0}, "k_e"), ({"K_s": -1.0}, "K_s"),
    ({"K_s": math.inf}, "K_s"), ({"s_max": -1.0}, "s_max"), ({"F_d_rate_max": -1.0}, "F_d_rate_max"),
    ({"structure": 2, "gain_form": 2}, "gain_form"),
])
def test_invalid_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ControllerParameters(**kwargs).validate()


def test_a_bad_parameter_through_the_fmu_is_a_one_line_error(fmu_dir):
    with pytest.raises(api.CosimError, match="structure"):
        api.run("rig-targets", set={"controller.structure": 4}, stop_time=0.1, build_dir=fmu_dir)
    with pytest.raises(api.CosimError, match="gain_form"):
        api.run("rig-targets", set={"controller.gain_form": 2}, stop_time=0.1, build_dir=fmu_dir)


# --- the regression tests of issue 11: one set of gains, every case of the table ---------------------------
CASES = {"rig": ({}, None), "rig, jacobi": ({}, "jacobi"), "k_e x0.5": ({"plant.k_e": 37.5e3}, None),
         "k_e x2": ({"plant.k_e": 150e3}, None), "beta x0.7": ({"plant.beta": 0.7 * 689e6}, None),
         "tau 25 ms": ({"plant.tau": 0.025}, None), "tau 50 ms": ({"plant.tau": 0.05}, None),
         "design model": ({"plant.valve_dynamics": False}, None)}


@pytest.fixture(scope="module")
def rig_cases(fmu_dir):
    return {name: metrics.of_results(api.run("rig-targets", set=s, coupling=c, build_dir=fmu_dir))
            for name, (s, c) in CASES.items()}


@pytest.mark.parametrize("case", CASES)
def test_rig_targets_meets_the_four_targets(rig_cases, case):
    values = rig_cases[case]
    assert targets.missed(values) == [], values
    assert 0.4 <= values["reaching_time_s"] <= 0.6 and values["overshoot_pct"] < 10
    assert values["steady_state_error_N"] < 10 and values["chattering_rms_N"] < 1


def test_the_baseline_misses_them_and_its_summary_names_rig_targets():
    values = {"reaching_time_s": 3.05, "overshoot_pct": 59.9, "steady_state_error_N": 535.0,
              "chattering_rms_N": 0.0015}
    assert targets.missed(values) == ["reaching_time_s", "overshoot_pct", "steady_state_error_N"]
    lines = targets.summary_lines(values, None)
    assert "reaching_time_s 3.05 (0.4-0.6 s) MISSED" in lines[0] and "chattering_rms_N 0.0015 (< 1 N) met" in lines[0]
    assert "hydraulic-vsc run rig-targets" in lines[-1]
    assert targets.missed({**values, "reaching_time_s": None})[0] == "reaching_time_s"
    good = {"reaching_time_s": 0.6, "overshoot_pct": 9.99, "steady_state_error_N": 0.0, "chattering_rms_N": 0.5}
    assert targets.summary_lines(good, "rig-targets")[-1] == "targets: all 4 met"


def test_the_run_summary_ends_with_the_targets(fmu_dir, tmp_path):
    """A real `hydraulic-vsc run`: the baseline's summary says what it misses and names rig-targets; rig-targets'
    says all four are met."""
    import subprocess
    import sys
    lines = {}
    for name in ("baseline", "rig-targets"):
        done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", name, "--build-dir", str(fmu_dir),
                               "--out", str(tmp_path / f"{name}.csv")], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        lines[name] = done.stdout.strip().splitlines()
    assert lines["baseline"][-2].startswith("targets: reaching_time_s 3.0") and "MISSED" in lines["baseline"][-2]
    assert "hydraulic-vsc run rig-targets" in lines["baseline"][-1]
    assert "MISSED" not in lines["rig-targets"][-2] and lines["rig-targets"][-1] == "targets: all 4 met"


def test_ringing_of_a_second_order_step_response():
    """The textbook step response of a mode (zeta 0.1, 5 Hz): the extrema after the first crossing are
    1000 exp(-k pi zeta / sqrt(1 - zeta^2)) every half period, so the log decrement gives zeta back exactly."""
    zeta, wn = 0.1, 2 * math.pi * 5.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(0.0, 4.0, 1e-4)
    tau = np.clip(t - 0.5, 0.0, None)
    F = np.where(t >= 0.5, 1000.0 * (1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta ** 2)
                                                                      * np.sin(wd * tau))), 0.0)
    F_d = np.where(t >= 0.5, 1000.0, 0.0)
    r = ringing.compute(t, F, F_d)
    assert r["ring_zeta"] == pytest.approx(zeta, rel=1e-2) and r["ring_Hz"] == pytest.approx(wd / (2 * math.pi), rel=1e-2)
    assert r["undershoot_N"] == pytest.approx(1000.0 * math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=1e-3)
    envelope = math.log(1000.0 / math.sqrt(1 - zeta ** 2) / 10.0) / (zeta * wn)   # the envelope falls to 10 N
    assert envelope - math.pi / wd < r["settling_time_s"] <= envelope


def test_the_targets_are_printed_only_after_a_single_step():
    values = {"reaching_time_s": 0.5, "overshoot_pct": 1.0, "steady_state_error_N": 0.0, "chattering_rms_N": 0.0}
    step, ramp = np.r_[np.zeros(5), np.full(5, 1000.0)], np.linspace(0.0, 1000.0, 10)
    stairs = np.r_[np.zeros(3), np.full(3, 1000.0), np.full(4, 400.0)]
    assert targets.summary_lines(values, None, step)[-1] == "targets: all 4 met"
    assert targets.summary_lines(values, None, ramp) == [] and targets.summary_lines(values, None, stairs) == []
    assert targets.excess("reaching_time_s", 0.2) == pytest.approx(0.5) and targets.excess("chattering_rms_N", 3.0) == 2.0


def test_s_max_keeps_an_unseen_spool_limit_from_winding_s_up(fmu_dir):
    """faults/valve-saturation on the rig (2 um of spool travel, far inside u_max): without the bound s winds
    up and F overshoots by tens of %; with rig-targets' s_max it stays under the 10 % target and settles."""
    point = {**api.load_scenario("rig-targets").parameters, "plant.valve_dynamics": True}
    runs = {s_max: metrics.of_results(api.run("faults/valve-saturation", build_dir=fmu_dir,
                                              set={**point, "controller.s_max": s_max})) for s_max in (0.0, 250.0)}
    assert runs[0.0]["overshoot_pct"] > 20.0
    assert runs[250.0]["overshoot_pct"] < 10.0 and runs[250.0]["steady_state_error_N"] < 10.0
