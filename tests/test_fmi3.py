"""FMI 3.0: the master runs an FMI 3.0 co-simulation plant built by pythonfmu3 from the same plant module."""
import subprocess
import sys

import numpy as np
import pytest

from hydraulic_vsc import api, build

pytest.importorskip("pythonfmu3")


@pytest.fixture(scope="module")
def fmi3_plant(tmp_path_factory):
    return build.build("HydraulicActuator3", tmp_path_factory.mktemp("fmi3"), fmi=3)


def test_the_fmi3_plant_gives_the_fmi2_plants_numbers(fmi3_plant, fmu_dir):
    """Same module, same integrator: the closed loop is the same to the last bit, under both couplings."""
    from fmpy import read_model_description
    md = read_model_description(str(fmi3_plant))
    assert md.fmiVersion == "3.0" and {u.name for u in md.unitDefinitions} >= {"N", "Pa", "m/s"}
    for coupling in ("gauss-seidel", "jacobi"):
        three = api.run(swap={"plant": str(fmi3_plant)}, stop_time=6.0, coupling=coupling, build_dir=fmu_dir)
        two = api.run(stop_time=6.0, coupling=coupling, build_dir=fmu_dir)
        assert three.units["plant.F"] == "N"
        for name in two.columns:
            assert np.array_equal(three[name], two[name]), name
    assert np.ptp(two["plant.F"]) > 100


def test_a_bad_parameter_fails_cleanly_and_the_process_survives(fmi3_plant, fmu_dir):
    """pythonfmu3's Fatal path releases objects twice, like pythonfmu's; the guard keeps the process whole
    (without it this script segfaulted at exit)."""
    script = f"""
import gc
from hydraulic_vsc import api
for i in range(6):
    try:
        api.run(swap={{"plant": {str(fmi3_plant)!r}}}, set={{"plant.V_i": 0.0}}, stop_time=0.1, build_dir={str(fmu_dir)!r})
    except api.RunFailed as e:
        assert "V_i must be > 0" in str(e), e
    gc.collect()
print(api.run(swap={{"plant": {str(fmi3_plant)!r}}}, stop_time=0.3, build_dir={str(fmu_dir)!r})["plant.F"][-1])
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
