"""Instances reset between runs (fmi2Reset, fmi3Reset) instead of made anew: the project's FMUs give a fresh
instance's numbers to the bit, and a sweep catches another tool's incomplete reset and makes instances anew."""
import json
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import api, build, reuse, store, sweep, yardstick
from hydraulic_vsc.master import FMU, CoSimulation

HERE = Path(__file__).parent


def same_bits(a, b):
    assert a.names() == b.names()
    for name in a.names():
        x, y = (np.ascontiguousarray(r[name], dtype=np.float64).view(np.uint64) for r in (a, b))
        assert np.array_equal(x, y), (name, reuse.difference(a, b))


@pytest.fixture
def resets(monkeypatch):
    """The number of resets done, by instance name."""
    count = {}
    original = FMU._reset

    def counted(self):
        count[self.instance] = count.get(self.instance, 0) + 1
        return original(self)
    monkeypatch.setattr(FMU, "_reset", counted)
    return count


# scenario, stop time, points run in turn on the same instances: parameters, events (the faults' valve sticking
# and freeing, noise switched on), the sensor's seeded noise, structure 2's memory
CASES = [("faults/valve-sticking", 1.2, [{"controller.K_sigma": 3000.0}, {"plant.beta": 6e8, "plant.x0": 1e-3},
                                          {}]),
         ("faults/force-noise", 2.7, [{"sensor.seed": 3}, {"sensor.seed": 4, "plant.k_e": 2e7}, {"sensor.seed": 3}]),
         ("rig-targets", 5.4, [{"controller.s_max": 100.0}, {"controller.T_f": 0.02}, {}])]


@pytest.mark.parametrize("name, stop_time, points", CASES, ids=[c[0] for c in CASES])
def test_project_fmus_after_reset_equal_fresh_runs(name, stop_time, points, fmu_dir, resets):
    sc = api.load_scenario(name)
    system = api.system_of(sc, api.resolve_fmus(sc, None, fmu_dir))
    system.keep_instances(sc.fmus)
    runs = []
    try:
        for point in points:
            system.parameters = system.checked({**sc.parameters, **point})
            runs.append(api.run_system(system, sc, stop_time=stop_time))
            same_bits(runs[-1], api.run(sc, set=point, stop_time=stop_time, build_dir=fmu_dir))
    finally:
        system.close()
    assert resets == {inst: len(points) - 1 for inst in sc.fmus}
    for a, b in zip(runs, runs[1:]):   # each run differs from the one before: equal runs would prove nothing
        assert not np.array_equal(a["plant.F"], b["plant.F"])


def test_fmi3_plant_after_reset_equals_fresh_runs(tmp_path, resets):
    pytest.importorskip("pythonfmu3")
    plant = build.build("HydraulicActuator3", tmp_path, fmi=3)
    signals = {"plant.u": {"type": "sine", "amplitude": 0.5, "frequency": 3.0}}
    system = CoSimulation({"plant": plant}, [], signals, {})
    system.keep_instances(["plant"])
    try:
        for beta in (6e8, 7.5e8, 6e8):
            system.parameters = system.checked({"plant.beta": beta})
            kept = system.run(0.003, 0.6)
            same_bits(kept, CoSimulation({"plant": plant}, [], signals, {"plant.beta": beta}).run(0.003, 0.6))
    finally:
        system.close()
    assert resets == {"plant": 2}



def test_a_sweep_resets_the_fmi3_editions_and_their_runs_equal_fresh_ones(fmu3_dir, tmp_path, resets):
    sc = api.load_scenario("faults/force-noise")
    sc.fmus = {inst: f"{name}3" for inst, name in sc.fmus.items()}   # the four FMI 3.0 editions
    sc.sweep = [{"sensor.seed": 3, "plant.k_e": 1e7}, {"sensor.seed": 4, "plant.k_e": 2e7},
                {"sensor.seed": 3, "plant.k_e": 1e7}]   # a sweep's points all set the same names
    sc.stop_time = 2.7
    rows, table = sweep.run(sc, out_dir=tmp_path, workers=1, build_dir=fmu3_dir.parent, keep=store.Keep(store.ALL))
    assert resets == {inst: len(sc.sweep) - 1 for inst in sc.fmus}
    for row, point in zip(rows, sc.sweep):
        same_bits(store.read_results(table.parent / row["file"]), api.run(sc, set=point, build_dir=fmu3_dir.parent))

@pytest.fixture(scope="module")
def accumulators(tmp_path_factory):
    """Scenarios of one C FMU, x += h k u: with a complete reset, and with one that keeps x."""
    out = tmp_path_factory.mktemp("reset")
    scenarios = {}
    for name in ("Accumulator", "LeakyReset"):
        fmu = yardstick.build(name, out, HERE / "fmus_c")
        scenarios[name] = out / f"{name}.json"
        scenarios[name].write_text(json.dumps({
            "fmus": {"acc": str(fmu)}, "signals": {"acc.u": {"type": "constant", "value": 1.0}},
            "step": 0.01, "stop_time": 0.5, "sweep": {"acc.k": [1.0, 2.0, 3.0, 2.0]}}))
    return scenarios


def sweep_y(scenario, out, **options):
    said = []
    rows, table = sweep.run(scenario, out_dir=out, workers=1, say=said.append, keep=store.Keep(["acc.y"]), **options)
    assert [r["status"] for r in rows] == ["ok"] * 4
    return [store.read_results(table.parent / r["file"])["acc.y"] for r in rows], said


def test_incomplete_reset_is_caught_and_the_sweep_falls_back(accumulators, tmp_path, resets):
    fresh, said = sweep_y(accumulators["LeakyReset"], tmp_path / "none", reuse="none")
    assert said == [] and resets == {}
    ys, said = sweep_y(accumulators["LeakyReset"], tmp_path / "all", reuse="all")
    assert len(said) == 1 and "acc (LeakyReset.fmu) are made anew" in said[0] and "differs" in said[0]
    assert resets == {"acc": 1}   # the check's one reset, none in the runs
    for a, b in zip(ys, fresh):
        assert np.array_equal(a, b)
    assert [y[-1] for y in ys] == pytest.approx([0.5, 1.0, 1.5, 1.0])   # x = k u t, as each run starts afresh


def test_complete_reset_of_another_tools_fmu_is_reused_with_all_only(accumulators, tmp_path, resets):
    fresh, _ = sweep_y(accumulators["Accumulator"], tmp_path / "none", reuse="none")
    ys, said = sweep_y(accumulators["Accumulator"], tmp_path / "project")   # the default: not the project's FMU
    assert said == [] and resets == {}
    ys, said = sweep_y(accumulators["Accumulator"], tmp_path / "all", reuse="all")
    assert said == [] and resets == {"acc": 1 + 3}   # the check's reset, then every run after the first
    for a, b in zip(ys, fresh):
        assert np.array_equal(a, b)


def test_reuse_mode_checked():
    with pytest.raises(Exception, match="reuse must be one of project, all, none"):
        sweep.run("baseline", reuse="some", out_dir="/nonexistent/never")


def test_the_projects_fmu_given_by_its_path_is_reset_too(fmu_dir, tmp_path, resets):
    import shutil
    from test_sweep import short
    copy = tmp_path / "elsewhere" / "my-plant.fmu"
    copy.parent.mkdir()
    shutil.copy(api.project_fmu("HydraulicActuator", fmu_dir), copy)
    assert build.is_project_fmu(copy) and not build.is_project_fmu(yardstick.build("Accumulator", tmp_path,
                                                                                   HERE / "fmus_c"))
    sweep.run(short(0.3), vary={"controller.K_sigma": [1500.0, 2500.0, 3000.0]}, swap={"plant": str(copy)},
              out_dir=tmp_path / "s", build_dir=fmu_dir, workers=1)
    assert resets == {"plant": 2, "controller": 2}
