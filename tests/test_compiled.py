"""The plant FMU's compiled kernel (hydraulic_vsc.compiled: plant/model.py and integrator.py through Cython
and gcc): the FMU says which kernel it carries, and its numbers are the Python plant's. test_plant's
test_fmu_matches_model compares the session's plant FMU with the Python module bit for bit as well."""
import numpy as np
import pytest

from hydraulic_vsc import api, build, compiled
from hydraulic_vsc.master import FMU

COMPILES = compiled.available()[0]


def test_the_plant_fmu_says_which_kernel_it_carries(fmu_dir):
    tool = FMU(fmu_dir / "HydraulicActuator.fmu", "plant").md.generationTool
    res = api.run(build_dir=fmu_dir, stop_time=0.03)
    if COMPILES:
        assert "plant kernel compiled (Cython" in tool
        assert ("OK", "plant kernel: compiled") in res.log["plant"]
    else:
        assert ("OK", "plant kernel: Python") in res.log["plant"]


@pytest.mark.skipif(not COMPILES, reason="no Cython or gcc: the plant FMU carries the Python kernel only")
def test_compiled_and_python_plant_fmus_give_the_same_numbers(fmu_dir, tmp_path):
    python_plant = build.build("HydraulicActuator", tmp_path, compiled=False)
    assert "plant kernel Python" in FMU(python_plant, "plant").md.generationTool
    ours = api.run(build_dir=fmu_dir, stop_time=6.0)
    theirs = api.run(swap={"plant": python_plant}, build_dir=fmu_dir, stop_time=6.0)
    assert ("OK", "plant kernel: Python") in theirs.log["plant"]
    for name in ours.columns:   # the bar: 1e-12 of each signal's range (measured: equal to the bit)
        a, b = ours[name], theirs[name]
        span = np.ptp(b) or 1.0
        assert np.max(np.abs(a - b)) <= 1e-12 * span, name
