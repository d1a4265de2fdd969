"""An event's parameter change shows at the exchange it happens at: the changed FMUs' outputs are read again
before anyone takes them, whether the FMU is in an algebraic loop, has no feedthrough, or runs alone.

Feedthrough.c is y = a u + b, b tunable; with a = 0, y = b does not depend on u, so `feedthrough none` is the
truth and the FMU is never read again after its inputs are set: only the event itself can refresh y."""
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from hydraulic_vsc import api, yardstick
from hydraulic_vsc.master import CoSimulation

HERE = Path(__file__).parent
EVENT = [{"time": 0.5, "set": {"one.b": 4.0}}]


@pytest.fixture(scope="module")
def feedthrough(tmp_path_factory):
    return yardstick.build("Feedthrough", tmp_path_factory.mktemp("events"), HERE / "fmus_c")


@pytest.mark.parametrize("a", [0.0, 0.4])
def test_an_event_on_a_loop_member_shows_at_its_exchange(feedthrough, a):
    """one: y1 = a u1 + b (b 2 -> 4 at 0.5), two: y2 = 0.5 y1 + 1, u1 = y2: y1 = (b + a) / (1 - a / 2)."""
    res = CoSimulation({"one": feedthrough, "two": feedthrough}, [("one.y", "two.u"), ("two.y", "one.u")],
                       parameters={"one.a": a, "one.b": 2.0, "two.a": 0.5, "two.b": 1.0}, events=EVENT).run(0.1, 1.0)
    b = np.where(res.time >= 0.5 - 1e-9, 4.0, 2.0)
    y1 = (b + a) / (1 - a * 0.5)
    assert np.abs(res["one.y"] - y1).max() <= 1e-9 * 8 and np.abs(res["two.y"] - (0.5 * y1 + 1)).max() <= 1e-9 * 8
    if a == 0:   # the reviewer's case, by hand
        assert (res["one.y"][5], res["two.y"][5]) == (4.0, 3.0)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_an_event_on_an_fmu_without_feedthrough_reaches_its_user_at_once(feedthrough, coupling):
    res = CoSimulation({"one": feedthrough, "two": feedthrough}, [("one.y", "two.u")], feedthrough={"one": "none"},
                       parameters={"one.a": 0.0, "one.b": 2.0, "two.a": 0.5, "two.b": 1.0}, events=EVENT
                       ).run(0.1, 1.0, coupling=coupling)
    assert list(res["one.y"]) == [2.0] * 5 + [4.0] * 6
    assert list(res["two.u"]) == list(res["one.y"])   # under jacobi too: the value at t_k, read after the event
    # two's y: gauss-seidel reads it after its input is set, jacobi after the step (a step late)
    assert list(res["two.y"]) == [2.0] * 5 + [3.0] * 6 if coupling == "gauss-seidel" else [2.0] * 6 + [3.0] * 5


def test_an_event_from_a_table_against_fmpy(feedthrough, tmp_path):
    """fmpy.simulate_fmu records each step's outputs before it applies the next inputs (and parameters), so
    its row at t_k shows what ours shows at t_(k-1); ours has the change at the event's exchange, as the FMI
    cross-check's references do."""
    table = tmp_path / "Feedthrough_in.csv"
    table.write_text("time,u,b\n0,1,2\n0.5,1,2\n0.5,1,4\n1,1,4\n")
    sc = api.fmu_scenario(feedthrough, table)
    ours = api.run(sc, set={"Feedthrough.a": 0.0}, feedthrough={"Feedthrough": "none"})
    theirs = simulate_fmu(str(feedthrough), start_time=0.0, stop_time=1.0, output_interval=0.1, output=["y"],
                          input=np.genfromtxt(table, delimiter=",", names=True), start_values={"a": 0.0})
    assert len(ours.time) == len(theirs) == 11
    assert np.array_equal(ours["Feedthrough.y"][:-1], theirs["y"][1:])
    assert ours["Feedthrough.y"][5] == 4.0 and ours["Feedthrough.y"][4] == 2.0
