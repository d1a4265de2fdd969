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


def direct_loop(h, stop, t_step, controller, valve_dynamics, events=(), sensor=None):
    """The gauss-seidel loop written directly on the plant and controller modules, without FMI: sample,
    command, hold over h. The acceleration estimate for T_lead is the slope of the last two samples of v.
    events: [(time, "plant.NAME" or "sensor.NAME", value)], applied at the first exchange at or after the time
    (plant.valve_stuck sets the model's stuck); sensor: SensorParameters fields, to measure F and v through
    the rig's sensors."""
    from hydraulic_vsc.controller import ControllerParameters, Slope, control
    from hydraulic_vsc.plant import HydraulicActuator, PlantParameters, Sensor, SensorParameters
    plant = HydraulicActuator(PlantParameters(), valve_dynamics=valve_dynamics)
    meter = Sensor(SensorParameters(**sensor)) if sensor is not None else None
    p, slope = ControllerParameters(**controller), Slope()
    F = []
    pending = sorted(events)
    for k in range(int(round(stop / h)) + 1):
        while pending and pending[0][0] <= k * h + 1e-9 * h:
            _, name, value = pending.pop(0)
            where, attr = name.split(".")
            if where == "sensor":
                setattr(meter.params, attr, value)
            elif attr == "valve_stuck":
                plant.stuck = value
            else:
                setattr(plant.params, attr, value)
                plant.retune()
        o = plant.outputs
        F_m, v_m = (o["F"], o["v"]) if meter is None else meter.measure(o["F"], o["x"], o["v"])[::2]
        c = control(p, F_m, 1000.0 if k * h >= t_step - 1e-12 else 0.0, v_m, o["p_i"], o["p_o"], slope.value(v_m))
        F.append(o["F"])
        plant.set_command(c.u)
        slope.advance(v_m, h)
        if meter is not None:
            meter.advance(o["x"], h)
        plant.advance(h)
    return np.array(F)


@pytest.mark.parametrize("options", [{}, {"T_lead": 0.0015, "phi": 100.0}])
def test_fmus_in_the_master_equal_the_direct_loop(fmu_dir, options):
    """The wrappers add nothing to the loop, including the T_lead option's memory of the last sample."""
    controller = {"K_sigma": 2000.0, **options}
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}}
    res = api.run(sc, set={"plant.valve_dynamics": False, **{f"controller.{k}": v for k, v in controller.items()}},
                  stop_time=1.2, build_dir=fmu_dir)
    F = direct_loop(0.003, 1.2, 0.1, controller, False)
    assert len(F) == len(res["plant.F"])
    assert np.max(np.abs(F - res["plant.F"])) < 1e-9 * 1000.0


def test_velocity_lead_removes_the_sampling_lag_on_the_design_model(fmu_dir):
    """At 3 ms the held command makes the velocity term h/2 late (T ~ 0.33 s, 16 % overshoot at
    K_sigma = 2000); leading v by h/2, with a 100 N boundary layer against the relay's limit cycle,
    brings the reaching time back near eq (16)'s 0.5 s without the overshoot (measured: 0.54 s, 1.8 %)."""
    sc = api.load_scenario("design-constant")
    plain = metrics.of_results(api.run(sc, set={"controller.K_sigma": 2000.0}, build_dir=fmu_dir))
    led = metrics.of_results(api.run(sc, set={"controller.K_sigma": 2000.0, "controller.T_lead": 0.0015,
                                              "controller.phi": 100.0}, build_dir=fmu_dir))
    assert plain["overshoot_pct"] > 10 and plain["reaching_time_s"] > 0.75
    assert led["overshoot_pct"] < 5 and led["reaching_time_s"] < 0.6 and led["steady_state_error_N"] < 10


def test_the_same_scenario_gives_bit_identical_results_in_this_and_a_fresh_process(fmu_dir, tmp_path):
    import subprocess
    import sys
    a = api.run(stop_time=6.0, build_dir=fmu_dir)
    b = api.run(stop_time=6.0, build_dir=fmu_dir)
    out = tmp_path / "fresh.csv"
    subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", "--build-dir", str(fmu_dir), "--stop-time", "6",
                    "--out", str(out)], check=True, capture_output=True, timeout=120)
    c = api.read_csv(out)   # the CSV holds repr precision: a float read back is the float written
    for name in a.columns:
        assert np.array_equal(a[name], b[name]) and np.array_equal(a[name], c[name]), name
    assert np.ptp(a["plant.F"]) > 100


def test_a_supply_pressure_drop_as_a_scenario_event(fmu_dir):
    """p_s falls to 60 % at 0.6 s and comes back at 1.6 s (a fault of the rig): the FMUs in the master give
    the direct loop's numbers, and the force is the fault-free one until the event."""
    p_s = 2650 * 6894.757293168
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}}
    sc.events = [{"time": 0.6, "set": {"plant.p_s": 0.6 * p_s}}, {"time": 1.6, "set": {"plant.p_s": p_s}}]
    fault = api.run(sc, set={"plant.valve_dynamics": False, "controller.K_sigma": 2000.0}, stop_time=2.4,
                    build_dir=fmu_dir)
    F = direct_loop(0.003, 2.4, 0.1, {"K_sigma": 2000.0}, False, [(0.6, "plant.p_s", 0.6 * p_s),
                                                                          (1.6, "plant.p_s", p_s)])
    assert np.max(np.abs(F - fault["plant.F"])) < 1e-9 * 1000.0
    sc.events = []
    clean = api.run(sc, set={"plant.valve_dynamics": False, "controller.K_sigma": 2000.0}, stop_time=2.4,
                    build_dir=fmu_dir)
    t = fault.time
    assert np.array_equal(fault["plant.F"][t <= 0.6], clean["plant.F"][t <= 0.6])
    assert np.max(np.abs(fault["plant.F"] - clean["plant.F"])) > 1.0


def test_an_event_on_a_fixed_parameter_is_refused(fmu_dir):
    sc = api.load_scenario()
    sc.events = [{"time": 1.0, "set": {"plant.V_i": 1e-5}}]
    with pytest.raises(api.CosimError, match="plant.V_i is fixed, not tunable"):
        api.run(sc, stop_time=2.0, build_dir=fmu_dir)


SENSED = [["plant.F", "sensor.F"], ["plant.x", "sensor.x"], ["plant.v", "sensor.v"], ["sensor.F_m", "controller.F"],
          ["sensor.v_m", "controller.v"], ["plant.p_i", "controller.p_i"], ["plant.p_o", "controller.p_o"],
          ["controller.u", "plant.u"]]


def test_sensor_faults_and_a_sticking_valve_equal_the_direct_loop(fmu_dir):
    """The rig's sensors between plant and controller (encoder velocity from the start, force noise and
    quantisation from 0.5 s), the spool stuck over [0.8, 1.1) s, then its travel limited to 1 um: the FMUs
    in the master give the direct loop's numbers, and each fault does what it says in the recorded signals."""
    sc = api.load_scenario()
    sc.fmus = {**sc.fmus, "sensor": "RigSensor"}
    sc.connections = SENSED
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}}
    events = [(0.5, "sensor.noise_F", 5.0), (0.5, "sensor.q_F", 2.0), (0.8, "plant.valve_stuck", True),
              (1.1, "plant.valve_stuck", False), (1.1, "plant.x_sp_max", 1e-6)]
    sc.events = [{"time": t, "set": {name: value}} for t, name, value in events]
    res = api.run(sc, set={"plant.valve_dynamics": False, "controller.K_sigma": 2000.0, "sensor.q_x": 1e-6,
                           "sensor.v_from_x": True, "sensor.seed": 7}, stop_time=1.5, build_dir=fmu_dir)
    F = direct_loop(0.003, 1.5, 0.1, {"K_sigma": 2000.0}, False, events, dict(q_x=1e-6, v_from_x=True, seed=7))
    assert np.max(np.abs(F - res["plant.F"])) < 1e-9 * 1000.0
    t, F_m, x_sp = res.time, res["sensor.F_m"], res["plant.x_sp"]
    assert np.array_equal(F_m[t < 0.5], res["plant.F"][t < 0.5])
    after = t >= 0.5
    assert np.array_equal(F_m[after], 2.0 * np.round(F_m[after] / 2.0))        # on the 2 N grid
    assert 4.0 < np.std(F_m[after] - res["plant.F"][after]) < 6.0              # noise 5 N, quantisation 2 N
    x_m, v_m = res["sensor.x_m"], res["sensor.v_m"]
    assert np.allclose(v_m[1:], np.diff(x_m) / 0.003, rtol=0, atol=1e-12)     # velocity from the encoder
    stuck = (t >= 0.8) & (t < 1.1)
    assert np.ptp(x_sp[stuck]) == 0.0 and np.ptp(res["controller.u"][stuck]) > 0.0
    assert np.max(np.abs(x_sp[t >= 1.1])) <= 1e-6 and np.max(np.abs(x_sp[t < 0.8])) > 1e-6
