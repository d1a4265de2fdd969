"""The fault study's scenarios (scenarios/faults/) run end to end, and each fault acts from its onset on:
the runs equal the fault-free one before it and differ after it."""
import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.analysis.report_faults import FAULTS as SHIPPED_FAULTS

FAULTS = [name for name in SHIPPED_FAULTS if name != "nominal"]


@pytest.fixture(scope="module")
def nominal(fmu_dir):
    return api.run("faults/nominal", stop_time=3.0, build_dir=fmu_dir)   # the constant law, the first point


def test_the_report_covers_every_shipped_fault():
    from hydraulic_vsc.scenario import shipped
    assert sorted(f"faults/{name}" for name in SHIPPED_FAULTS) == sorted(n for n in shipped() if n.startswith("faults/"))


@pytest.mark.parametrize("name", FAULTS)
def test_a_fault_acts_from_its_onset(fmu_dir, nominal, name):
    sc = api.load_scenario(f"faults/{name}")
    faulty = api.run(sc, stop_time=3.0, build_dir=fmu_dir)
    onset = min((e["time"] for e in sc.events), default=0.5)   # no events: a fault from the start, seen at the step
    t, F, clean = faulty.time, faulty["plant.F"], nominal["plant.F"]
    before = t < onset - 1e-9
    assert np.array_equal(F[before], clean[before])
    assert np.max(np.abs(F[~before] - clean[~before])) > 0.5   # N: an effect, not a rounding difference
    assert np.all(np.isfinite(F)) and faulty.complete
