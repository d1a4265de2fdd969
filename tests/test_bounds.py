"""Every declared bound of every FMU the project builds is a value the FMU accepts: a tool that offers a
parameter's declared min and max (OMSimulator, a Simulink mask, an SSP editor) must not get fmi2Fatal at
the edge. Each bound is set alone, the others left at their defaults, and the FMU initialised and stepped."""
import numpy as np
import pytest

from hydraulic_vsc.master import FMU, CoSimulation


def bounds(path):
    fmu = FMU(path, "m")
    return [(name, which, getattr(v, which)) for name in fmu.names("parameter") for v in [fmu.variables[name]]
            for which in ("min", "max") if getattr(v, which) is not None]


def test_every_declared_bound_is_accepted(editions):
    tried, refused = 0, []
    for model, path in editions.items():
        for name, which, value in bounds(path):
            tried += 1
            try:
                res = CoSimulation({"m": path}, parameters={f"m.{name}": value}).run(0.003, 0.006)
                assert all(np.all(np.isfinite(c)) for c in res.columns.values())
            except Exception as e:
                refused.append(f"{model}.{name} = {value} ({which}): {e}")
    assert tried >= 15 and not refused, "\n".join(refused)


def test_a_strict_bound_is_not_declared_but_still_checked(editions):
    plant = FMU(editions["HydraulicActuator"], "m")
    assert plant.variables["A_i"].min is None and plant.variables["d"].min == "0.0"
    with pytest.raises(Exception, match="A_i must be > 0"):
        CoSimulation({"m": editions["HydraulicActuator"]}, parameters={"m.A_i": 0.0}).run(0.003, 0.003)


def test_k_p_zero_is_the_constant_law(fmu_dir):
    from hydraulic_vsc.controller import ControllerParameters, reaching_time
    law2 = ControllerParameters(reaching_law=2, K_p=0.0)
    assert reaching_time(law2, 1000.0) == reaching_time(ControllerParameters(reaching_law=1), 1000.0) == 0.5
    assert reaching_time(ControllerParameters(reaching_law=2, K_p=1e-9), 1000.0) == pytest.approx(0.5, rel=1e-6)
