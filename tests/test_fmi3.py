"""FMI 3.0: the editions of the four FMUs that `build --fmi3` makes (pythonfmu3) from the same wrappers and
declarations as the FMI 2.0 ones: what they declare, and their numbers in this master (alone, together, mixed
with FMI 2.0 FMUs, through an SSP archive) and in fmpy, against the FMI 2.0 editions'."""
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from hydraulic_vsc import api, build

pytest.importorskip("pythonfmu3")
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def declared(path):
    """{name: what the model description says of it, in terms both versions share}, the units' definitions and
    {output: the names of the inputs it depends on}."""
    md = read_model_description(str(path))
    variables = {v.name: (TYPES.get(v.type, v.type), v.causality, v.variability, v.initial, v.description,
                          v.unit, v.min, v.max) for v in md.modelVariables if v.causality != "independent"}
    units = {u.name: None if u.baseUnit is None else
             {k: getattr(u.baseUnit, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")}
             for u in md.unitDefinitions}
    depends = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert all(u.dependencies is not None for u in md.outputs)   # every output says what it depends on
    assert set(depends) == {n for n, v in variables.items() if v[1] == "output"}
    return variables, units, depends, md


@pytest.mark.parametrize("model", build.FMUS)
def test_each_edition_declares_what_the_fmi2_fmu_declares(model, fmu_dir, fmu3_dir):
    """Names, types, causality, variability, initial, descriptions, units with their SI definitions, min and max,
    the outputs' dependencies and the default experiment: equal, from one declaration; FMI 3.0 adds its
    independent variable."""
    two, three = declared(fmu_dir / f"{model}.fmu"), declared(fmu3_dir / f"{model}3.fmu")
    for mine, theirs in zip(two[:3], three[:3]):
        assert mine == theirs
    assert any(v[5] for v in two[0].values()) or model == "SignalSource"
    md2, md3 = two[3], three[3]
    assert md3.fmiVersion == "3.0" and md3.description == md2.description
    assert [v.causality for v in md3.modelVariables].count("independent") == 1
    experiment = lambda md: (md.defaultExperiment.startTime, md.defaultExperiment.stopTime,
                             md.defaultExperiment.stepSize)
    assert experiment(md2) == experiment(md3)


def test_the_closed_loop_in_fmi3_gives_the_fmi2_numbers(fmu_dir, fmu3_dir):
    """The plant and the controller in FMI 3.0, and a mixed system (FMI 3.0 plant, FMI 2.0 controller): the same
    modules, so the same loop to the last bit, under both couplings."""
    three = {"plant": str(fmu3_dir / "HydraulicActuator3.fmu"), "controller": str(fmu3_dir / "VSCForceController3.fmu")}
    for coupling in ("gauss-seidel", "jacobi"):
        two = api.run(stop_time=6.0, coupling=coupling, build_dir=fmu_dir)
        assert np.ptp(two["plant.F"]) > 10
        for swap in (three, {"plant": three["plant"]}):
            other = api.run(swap=swap, stop_time=6.0, coupling=coupling, build_dir=fmu_dir)
            assert other.units["plant.F"] == "N"
            assert list(other.columns) == list(two.columns)
            for name in two.columns:
                assert np.array_equal(other[name], two[name]), (coupling, sorted(swap), name)


def test_the_sensor_and_a_signal_source_in_fmi3(fmu_dir, fmu3_dir):
    """A fault scenario through the rig's sensor with noise and quantisation, the sensor in FMI 3.0; and each
    signal kind from the FMI 3.0 SignalSource: the FMI 2.0 numbers to the bit."""
    scenario = "faults/force-noise"
    two = api.run(scenario, stop_time=3.0, build_dir=fmu_dir)
    three = api.run(scenario, swap={"sensor": str(fmu3_dir / "RigSensor3.fmu")}, stop_time=3.0, build_dir=fmu_dir)
    noisy = two.time > 2.5   # the noise's event
    assert np.all(two["sensor.F_m"][~noisy] == two["plant.F"][~noisy])
    assert np.all(two["sensor.F_m"][noisy] != two["plant.F"][noisy])
    for name in two.columns:
        assert np.array_equal(three[name], two[name]), name
    from hydraulic_vsc.master import CoSimulation
    for spec in ({"type": 2, "time": 0.01, "initial": 1.0, "final": 3.0}, {"type": 3, "start_time": 0.0,
                 "duration": 0.02, "initial": 0.0, "final": 1.0}, {"type": 4, "amplitude": 2.0, "frequency": 20.0}):
        runs = [CoSimulation({"s": path}, parameters={f"s.{k}": v for k, v in spec.items()}).run(0.003, 0.03)["s.y"]
                for path in (fmu_dir / "SignalSource.fmu", fmu3_dir / "SignalSource3.fmu")]
        assert np.ptp(runs[0]) > 0 and np.array_equal(*runs), spec


@pytest.mark.parametrize("model", build.FMUS)
def test_fmpy_runs_each_edition_as_it_runs_the_fmi2_fmu(model, fmu_dir, fmu3_dir):
    """fmpy's simulate_fmu on its FMI 3.0 path (FMU3Slave) gives what it gives for the FMI 2.0 FMU."""
    values = {"HydraulicActuator": {"u": 0.5}, "VSCForceController": {"F_d": 1000.0, "p_i": 1e7},
              "RigSensor": {"F": 12.5, "q_F": 5.0}, "SignalSource": {"type": 3, "final": 2.0, "duration": 0.02}}[model]
    runs = [simulate_fmu(str(path), start_values=values, stop_time=0.03, output_interval=0.003)
            for path in (fmu_dir / f"{model}.fmu", fmu3_dir / f"{model}3.fmu")]
    names = [n for n in runs[0].dtype.names if n != "time"]
    assert any(np.any(runs[0][n] != 0) for n in names)
    for name in ["time"] + names:
        assert np.array_equal(runs[0][name], runs[1][name]), name


def test_an_ssp_archive_of_fmi3_components(fmu_dir, fmu3_dir, tmp_path):
    """export-ssp of a system of FMI 3.0 FMUs carries FMI 3.0 components (the signal's source too); our master
    runs it back with the direct run's numbers, which are the FMI 2.0 system's."""
    import zipfile
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.3, "initial": 0.0, "final": 1000.0}}
    sc.stop_time = 0.9
    swap = {"plant": str(fmu3_dir / "HydraulicActuator3.fmu"), "controller": str(fmu3_dir / "VSCForceController3.fmu")}
    archive = api.export_ssp(sc, tmp_path / "system3.ssp", swap=swap, build_dir=fmu3_dir.parent)
    with zipfile.ZipFile(archive) as z:
        assert {n for n in z.namelist() if n.endswith(".fmu")} == {
            "resources/HydraulicActuator3.fmu", "resources/VSCForceController3.fmu", "resources/SignalSource3.fmu"}
    back = api.run(str(archive), build_dir=fmu_dir)
    two = api.run(sc, build_dir=fmu_dir)
    assert np.ptp(two["plant.F"]) > 10
    for name in two.columns:
        assert np.array_equal(back[name], two[name]), name


def test_a_bad_parameter_fails_cleanly_and_the_process_survives(fmu3_dir, fmu_dir):
    """pythonfmu3's Fatal path releases objects twice, like pythonfmu's; the guard keeps the process whole
    (without it this script segfaulted at exit)."""
    plant = str(fmu3_dir / "HydraulicActuator3.fmu")
    script = f"""
import gc
from hydraulic_vsc import api
for i in range(6):
    try:
        api.run(swap={{"plant": {plant!r}}}, set={{"plant.p_e": 3e7}}, stop_time=0.1, build_dir={str(fmu_dir)!r})
    except api.RunFailed as e:
        assert "p_e must be below p_s" in str(e), e
    gc.collect()
print(api.run(swap={{"plant": {plant!r}}}, stop_time=0.3, build_dir={str(fmu_dir)!r})["plant.F"][-1])
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
