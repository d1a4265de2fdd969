"""The controller's structure 3 (controller/adaptive.py, controller/stiffness.py): the stiffness estimator on its
own, the reference model against its formula, the FMU in the master against a loop written directly on the
modules, structures 1 and 2 untouched by the new parameters, and the regression cases of rig-adaptive."""
import dataclasses
import math

import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.analysis import metrics, targets
from hydraulic_vsc.controller import ControllerParameters
from hydraulic_vsc.controller.adaptive import ReferenceModel, reference_frequency
from hydraulic_vsc.controller.stiffness import StiffnessEstimator

from test_integral import direct_loop, stepped

H = 0.003
ADAPTIVE = {k.split(".", 1)[1]: v for k, v in api.load_scenario("rig-adaptive").parameters.items()
            if k.startswith("controller.")}


def record(k, d=1000.0, stop=1.0, x0=0.0, F0=0.0, travel=0.01, noise=0.0, seed=0):
    """A synthetic step of the load: x from x0 by `travel` along a smooth S (0.5 s), F = F0 + k (x - x0) + d v
    with white noise of `noise` N; (F, x, v) per 3 ms sample."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, stop, H)
    shape = np.clip(t / 0.5, 0.0, 1.0)
    x = x0 + travel * (3 * shape ** 2 - 2 * shape ** 3)
    v = np.gradient(x, H)
    return list(zip(F0 + k * (x - x0) + d * v + noise * rng.standard_normal(len(t)), x, v))


def feed(est, samples):
    return [est.advance(H, *s) for s in samples]


def test_the_estimator_converges_on_a_force_position_record():
    """k = 3 x nominal with a damper and 5 N of noise: the damper's d v does not bias the slope (v is a regressor
    of the fit); the nominal k_e stands until x has moved x_min."""
    est = StiffnessEstimator(ControllerParameters(structure=3))
    samples = record(225e3, travel=1000 / 225e3, noise=5.0)
    feed(est, samples[:5])
    assert est.estimate == 75e3                       # not informed yet: the fallback
    feed(est, samples[5:])
    assert est.estimate == pytest.approx(225e3, rel=0.03)
    assert est.resets == 0


def test_a_fit_of_x_alone_is_biased_by_the_damper():
    """The reason for v as a regressor: with it removed the soft load's estimate is several per cent low."""
    p = ControllerParameters(structure=3)
    full, naive = StiffnessEstimator(p), StiffnessEstimator(p)
    samples = record(22.5e3, d=1000.0, travel=1000 / 22.5e3)
    feed(full, samples)
    for F, x, v in samples:     # the same fit with v kept constant: no second regressor
        naive.advance(H, F, x, 0.1)
    assert full.estimate == pytest.approx(22.5e3, rel=0.01)
    assert naive.estimate < 0.97 * 22.5e3


def ringing(k, m=12.0, d=1000.0, f=10.0, travel=0.02, ring=0.3, noise=5.0, seed=0):
    """A step of the load as after a load change: record()'s S with a decaying 10 Hz ringing of 30 % of the travel
    on it, F = k x + d v + m a (a the mass term, the rig's m_a = 12 kg) with white noise of `noise` N."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 1.0, H)
    shape = np.clip(t / 0.5, 0.0, 1.0)
    x = travel * (3 * shape ** 2 - 2 * shape ** 3 + ring * np.exp(-t / 0.15) * np.sin(2 * np.pi * f * t))
    v = np.gradient(x, H)
    return list(zip(k * x + d * v + m * np.gradient(v, H) + noise * rng.standard_normal(len(t)), x, v))


def test_a_fit_without_the_mass_is_biased_on_a_transient():
    """The reason for a as a regressor (fit_mass): on a ringing step (no resets, so the two fits see the same
    memory) the mass term m a, in phase with the ringing's -x, pulls the fit of x and v low (measured 2.4 %);
    with a the estimate is within 1.5 % (the difference quotient of the filtered v lags the record's central a
    by half a sample, and 5 N of noise; measured 1.3 %) and the mass within 10 %."""
    full = StiffnessEstimator(ControllerParameters(structure=3, e_reset=1e9))
    naive = StiffnessEstimator(ControllerParameters(structure=3, fit_mass=False, e_reset=1e9))
    samples = ringing(15e3)
    feed(full, samples)
    feed(naive, samples)
    assert naive.estimate < 0.98 * 15e3
    assert full.estimate == pytest.approx(15e3, rel=0.015)
    assert full.slopes[2] == pytest.approx(12.0, rel=0.1)


def test_the_estimator_does_not_move_at_rest():
    """At rest (v below v_min, noise on F and v) the fit takes nothing in: the estimate and its memory stay."""
    est = StiffnessEstimator(ControllerParameters(structure=3))
    feed(est, record(150e3, travel=1000 / 150e3))
    k, n = est.estimate, est.n
    rng = np.random.default_rng(1)
    x_end = 1000 / 150e3
    feed(est, [(1000.0 + 5 * rng.standard_normal(), x_end, 2e-4 * rng.standard_normal()) for _ in range(3000)])
    assert est.estimate == k and est.n == n and est.resets == 0


def test_the_estimator_resets_on_a_load_change_and_learns_the_new_load():
    """The load stiffens five-fold at rest: the force leaves the fitted line, the memory is dropped at once (a
    second time at most: the low-pass still carries the jump when the new fit starts) and the fit learns the new
    load from the motion that follows."""
    est = StiffnessEstimator(ControllerParameters(structure=3))
    first = record(75e3, travel=1000 / 75e3)
    feed(est, first)
    assert est.estimate == pytest.approx(75e3, rel=0.02)
    x1 = first[-1][1]
    # the stiffer load: the same position now carries 5000 N, and the piston moves back until 1000 N
    after = record(375e3, x0=x1, F0=5000.0, travel=-4000 / 375e3)
    est_after = []
    for sample in after:
        est_after.append((est.advance(H, *sample), est.estimate))
    dropped = [d for d, _ in est_after]
    first = dropped.index(True)
    assert 1 <= est.resets <= 2 and first < 10
    # at the drop the estimate takes F / F_line of itself, before the new fit has any motion
    assert est_after[first][1] == pytest.approx(375e3, rel=0.1)
    assert est.estimate == pytest.approx(375e3, rel=0.03)


def test_a_softer_load_keeps_the_old_estimate_until_the_new_fit():
    """The load softens five-fold at rest: the memory is dropped, and until the new fit has x_min of motion the
    old, stiffer estimate stands (the side of less gain)."""
    est = StiffnessEstimator(ControllerParameters(structure=3))
    first = record(75e3, travel=1000 / 75e3)
    feed(est, first)
    k = est.estimate
    after = record(15e3, x0=first[-1][1], F0=200.0, travel=800 / 15e3)
    states = [(est.advance(H, *sample), est.estimate, est.informed()) for sample in after]
    first_drop = [d for d, _, _ in states].index(True)
    assert states[first_drop][1] == k
    assert est.estimate == pytest.approx(15e3, rel=0.03)


def test_the_estimate_stays_within_its_bounds():
    p = ControllerParameters(structure=3, k_e_min=50e3, k_e_max=100e3)
    stiff, negative = StiffnessEstimator(p), StiffnessEstimator(p)
    feed(stiff, record(400e3, travel=1000 / 400e3))
    feed(negative, record(-20e3, d=0.0, travel=0.01))
    # a negative slope is not a load: never taken, so the nominal k_e stands (clamped, it would be k_e_min, the
    # largest gain there is)
    assert stiff.estimate == 100e3 and negative.estimate == 75e3 and negative.fitted is None


def test_the_reference_model_first_reaches_the_step_at_t_ref():
    """omega from T_ref and zeta_ref (the underdamped step response, worked by hand) puts the first crossing
    of F_d at T_ref, within the backward-Euler model's first-order error (a few steps at 3 ms)."""
    p = ControllerParameters(structure=3, T_ref=0.45, zeta_ref=0.7)
    w = reference_frequency(p)
    assert w * math.sqrt(1 - 0.49) * 0.45 == pytest.approx(math.pi - math.acos(0.7), rel=1e-12)
    model, F = ReferenceModel(p), []
    model.restart(0.0)
    model.back = False
    for _ in range(400):
        model.advance(H, 1000.0)
        F.append(model.F_r)
    first = H * (1 + next(i for i, f in enumerate(F) if f >= 1000.0))
    assert first == pytest.approx(0.45, abs=5 * H)
    assert max(F) == pytest.approx(1000 * (1 + math.exp(-math.pi * 0.7 / math.sqrt(1 - 0.49))), rel=0.02)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_structure_3_in_the_master_equals_the_loop_on_the_modules(fmu_dir, tmp_path, coupling):
    """Steps 0 -> 1000 -> 400 N on the rig, the estimate from the integrated velocity: the wrapper adds nothing
    to structure 3's memory (the reference model, the estimator, z, the filter)."""
    steps = [(0.1, 1000.0), (1.0, 400.0)]
    signals, text = stepped(steps)
    (tmp_path / "steps.csv").write_text(text)
    sc = api.load_scenario("rig-adaptive")
    sc.signals, sc.folder = signals, tmp_path
    res = api.run(sc, stop_time=1.8, coupling=coupling, build_dir=fmu_dir)
    F = direct_loop(H, 1.8, steps, ADAPTIVE, jacobi=coupling == "jacobi")
    assert len(F) == len(res["plant.F"]) and np.max(np.abs(F - res["plant.F"])) < 1e-9 * 1000.0
    assert res["controller.k_e_hat"][-1] != 75e3       # it has learnt something
    assert abs(res["controller.F_r"][-1] - 400.0) < 0.05 * 600.0     # the model, within 5 % of the step


def test_structures_1_and_2_ignore_structure_3s_parameters(fmu_dir):
    """Bit for bit: eq (22) and structure 2 (rig-targets) with every structure-3 parameter changed."""
    changed = {"controller.T_ref": 0.3, "controller.zeta_ref": 0.5, "controller.T_ff": 0.0,
               "controller.T_back": 0.2, "controller.x_input": True, "controller.restart": False,
               "controller.T_k": 0.0, "controller.T_e": 1.0, "controller.v_min": 0.0, "controller.x_min": 1e-3,
               "controller.e_reset": 1.0, "controller.k_e_min": 1e3, "controller.k_e_max": 1e7}
    for name in ("baseline", "rig-targets"):
        a = api.run(name, stop_time=5.6, build_dir=fmu_dir)
        b = api.run(name, stop_time=5.6, set=changed, build_dir=fmu_dir)
        assert all(np.array_equal(a[n], b[n]) for n in a.columns), name


@pytest.mark.parametrize("kwargs,name", [
    ({"structure": 3, "T_ref": 0.0}, "T_ref"), ({"structure": 3, "zeta_ref": 1.0}, "zeta_ref"),
    ({"structure": 3, "T_e": 0.0}, "T_e"), ({"structure": 3, "v_min": -1.0}, "v_min"),
    ({"structure": 3, "n_f": 0}, "n_f"), ({"structure": 2, "n_f": 5}, "n_f"),
    ({"structure": 3, "x_min": 0.0}, "x_min"), ({"structure": 3, "e_reset": 0.0}, "e_reset"),
    ({"structure": 3, "T_back": 0.0}, "T_back"), ({"structure": 3, "T_ff": -0.1}, "T_ff"),
    ({"structure": 3, "T_k": math.nan}, "T_k"), ({"structure": 3, "k_e_min": 2e5, "k_e_max": 1e5}, "k_e_min"),
    ({"structure": 3, "k_e": 3e6}, "k_e"), ({"structure": 3, "gain_form": 2}, "gain_form"),
    ({"structure": 3, "x_input": 1}, "x_input"),
])
def test_invalid_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ControllerParameters(**kwargs).validate()


def test_a_bad_parameter_through_the_fmu_is_a_one_line_error(fmu_dir):
    with pytest.raises(api.CosimError, match="k_e_min"):
        api.run("rig-adaptive", set={"controller.k_e_min": 1e6}, stop_time=0.1, build_dir=fmu_dir)


# --- regression cases of rig-adaptive ---------------------------------------------------------------------
CASES = {"rig": ({}, None), "k_e x3": ({"plant.k_e": 225e3}, None), "jacobi": ({}, "jacobi")}


@pytest.mark.parametrize("case", CASES)
def test_rig_adaptive_meets_the_four_targets(fmu_dir, case):
    s, coupling = CASES[case]
    res = api.run("rig-adaptive", set=s, coupling=coupling, build_dir=fmu_dir)
    values = metrics.of_results(res)
    assert targets.missed(values) == [], values
    k_e = s.get("plant.k_e", 75e3)
    assert res["controller.k_e_hat"][-1] == pytest.approx(k_e, rel=0.05)     # what it believes, and is


@pytest.mark.parametrize("factor", [5.0, 0.2])
def test_rig_adaptive_recovers_from_a_load_that_changes(fmu_dir, factor):
    """F_d = 1000 N held, the load stiffens five-fold (softens to a fifth) at 7.5 s: back within 10 N for good
    within 1 s, the estimate within 5 % of the new load (the fit learns on the transient, where the load's mass
    term m_a a is not negligible: a as a regressor keeps it from ending about 30 % low after a softening;
    measured 0.99 and 1.006 of the new load)."""
    sc = dataclasses.replace(api.load_scenario("rig-adaptive"),
                             events=[{"time": 7.5, "set": {"plant.k_e": factor * 75e3}}])
    res = api.run(sc, build_dir=fmu_dir)
    t, F = res.time, res["plant.F"]
    off = np.flatnonzero((t >= 7.5) & (np.abs(F - 1000.0) > 10.0))
    assert len(off) and t[off[-1]] - 7.5 < 1.0
    ratio = res["controller.k_e_hat"][-1] / (factor * 75e3)
    assert ratio == pytest.approx(1.0, rel=0.05)


def test_the_position_input_serves_the_estimate(fmu_dir):
    """x_input with the plant's x connected: the same targets, the estimator's position the plant's."""
    sc = api.load_scenario("rig-adaptive")
    sc = dataclasses.replace(sc, connections=[*sc.connections, ["plant.x", "controller.x"]])
    res = api.run(sc, set={"controller.x_input": True, "plant.k_e": 150e3}, build_dir=fmu_dir)
    assert targets.missed(metrics.of_results(res)) == []
    assert np.array_equal(res["controller.x_hat"], res["plant.x"])
    assert res["controller.k_e_hat"][-1] == pytest.approx(150e3, rel=0.05)
