"""An FMU from another tool in the plant's slot: a C plant with other names and units, through a name
map and unit-scaled connections."""
import json

import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.analysis import metrics
from hydraulic_vsc.master import CosimError

C_NAMES = {"u": "valve_cmd", "F": "force", "v": "velocity", "p_i": "pressure_in", "p_o": "pressure_out",
           "tau": "valve_lag"}
SCALED = [{"from": "plant.F", "to": "controller.F", "factor": 1000.0},     # kN -> N
          ["plant.v", "controller.v"],
          {"from": "plant.p_i", "to": "controller.p_i", "factor": 1e5},    # bar -> Pa
          {"from": "plant.p_o", "to": "controller.p_o", "factor": 1e5},
          ["controller.u", "plant.u"]]


def c_scenario(c_plant, tmp_path, **changes):
    sc = {"base": "design-constant", "fmus": {"controller": "VSCForceController", "plant": str(c_plant)},
          "names": {"plant": C_NAMES}, "connections": SCALED,
          "parameters": {"plant.tau": 0.0, "controller.K_sigma": 2000.0}, **changes}
    path = tmp_path / "c.json"
    path.write_text(json.dumps(sc))
    return api.load_scenario(str(path))


def test_the_c_plant_takes_the_plants_place(c_plant, tmp_path, fmu_dir):
    """Same equations, other integrator (RK4 at 10 us against Dormand-Prince at rtol 1e-6) and units.

    Until the surface is reached the loops agree within 1 N of the 1000 N step (measured 0.45 N); once
    the law switches on the surface, the two integrators' small differences pick different switching
    samples, so there the test compares the metrics, not the samples.
    """
    sc = c_scenario(c_plant, tmp_path)
    sc.parameters.pop("plant.valve_dynamics")
    theirs = api.run(sc, build_dir=fmu_dir)
    ours = api.run("design-constant", set={"controller.K_sigma": 2000.0}, build_dir=fmu_dir)
    # columns carry the system's names, in the FMU's units: plant.F is in kN here
    assert {"plant.F", "plant.u", "plant.p_i"} <= set(theirs.columns) and "plant.force" not in theirs.columns
    F = 1000.0 * theirs["plant.F"]
    assert np.array_equal(theirs["controller.F"], F)
    a = metrics.of_results(ours)
    b = metrics.of_results(theirs)   # reads controller.F, in N, since plant.F is in kN
    assert theirs.units["plant.F"] == "kN" and metrics.force_column(theirs) == "controller.F"
    reached = theirs.time < 0.5 + a["reaching_time_s"]
    assert np.max(np.abs(F - ours["plant.F"])[reached]) < 1.0
    assert b["reaching_time_s"] == pytest.approx(a["reaching_time_s"], abs=1e-3)
    assert b["overshoot_pct"] == pytest.approx(a["overshoot_pct"], abs=0.5)
    assert abs(b["steady_state_error_N"] - a["steady_state_error_N"]) < 0.5


def test_units_that_differ_need_a_factor(c_plant, tmp_path, fmu_dir):
    sc = c_scenario(c_plant, tmp_path, connections=[["plant.F", "controller.F"], *SCALED[1:]])
    with pytest.raises(CosimError, match=r"the units differ on 1 connection\(s\), plant.F \[kN\] -> "
                                         r"controller.F \[N\]: .*--scale controller.F=1000"):
        api.run(sc, build_dir=fmu_dir)


@pytest.mark.parametrize("names, message", [
    ({**C_NAMES, "F": "forse"}, "has no variable 'forse' \\(name map F -> forse\\)"),
    ({"u": "valve_cmd", "position": "valve_lag"}, "hides the FMU's own 'position'"),
    ({**C_NAMES, "x": "force"}, "gives two names to one variable"),
])
def test_bad_name_maps_are_named(c_plant, tmp_path, fmu_dir, names, message):
    sc = c_scenario(c_plant, tmp_path, names={"plant": names})
    with pytest.raises(CosimError, match=message):
        api.run(sc, build_dir=fmu_dir)


@pytest.mark.parametrize("connection, message", [
    ({"from": "plant.F", "to": "controller.F", "factor": "1000"}, "factor must be a finite number"),
    ({"from": "plant.F", "to": "controller.F", "gain": 2}, "a connection object has keys"),
    (["plant.F"], "each connection must be"),
])
def test_bad_connections_are_named(c_plant, tmp_path, fmu_dir, connection, message):
    with pytest.raises(CosimError, match=message):
        sc = c_scenario(c_plant, tmp_path, connections=[connection, *SCALED[1:]])
        api.run(sc, build_dir=fmu_dir)
