"""What a system's runs share (a sweep's worker keeps its system and resets its instances): an instance's prepared
set calls, FMU.set's per type and value references and a writer of scalars; the columns of the FMUs in an
order, the driven inputs. What the calls set is what fmpy's methods set, a failing one is reported as fmpy's
is, an array's writer is still made anew, holding the elements it does not write; runs with other parameters
and couplings in turn equal fresh systems' runs."""
import math
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import yardstick
from hydraulic_vsc.master import FMU, CoSimulation, CosimError
from test_fmi_standard import pythonfmu3_build

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def typed_fmu(tmp_path_factory):
    """Typed.fmu (tests/fmus_c/Typed.c): a Real, an Integer, an Enumeration, a Boolean, a String each way."""
    return yardstick.build("Typed", tmp_path_factory.mktemp("typed"), HERE / "fmus_c")


@pytest.fixture(scope="module")
def wide3(tmp_path_factory):
    return pythonfmu3_build("Wide3", tmp_path_factory.mktemp("wide3-kept"))


def kept(path, name):
    """The FMU instantiated, kept for reset (FMU.reuse), in initialization mode."""
    fmu = FMU(path, name)
    fmu.reuse = True
    fmu.instantiate(0.0, 1.0)
    fmu.enter_initialization()
    return fmu


def again(fmu):
    """The instance terminated and reset (not made anew), in initialization mode again."""
    fmu.free()
    fmu.instantiate(0.0, 1.0)
    fmu.enter_initialization()


def test_set_of_each_type_reads_back_as_through_fmpy_across_resets(typed_fmu):
    """The parameters and inputs of every type set at once, then others of the same names, after a reset: the
    values read back (fmpy's own getters) are those set, the Boolean and Enumeration too; the String (fmpy's
    method) as well. A kept call of one type does not serve another's value references."""
    fmu = kept(typed_fmu, "kept-typed")
    names = ["scale", "inc", "r", "n", "mode", "flag", "label"]
    read = {"getReal": ["scale", "r"], "getInteger": ["inc", "n", "mode"], "getBoolean": ["flag"],
            "getString": ["label"]}
    try:
        for values in ([2.5, -3, 0.125, 7, 2, True, "one"], [-1e-300, 5, 3.0, -2**31, 3, False, "two"]):
            fmu.set(names, values, time=0.0)
            got = {}
            for call, these in read.items():
                got.update(zip(these, fmu.call(call, [fmu.variable(x).valueReference for x in these])))
            expected = dict(zip(names, values))
            expected["label"] = expected["label"].encode()
            assert got == expected
            for name, value in (("r", 1.5), ("n", 6), ("flag", True)):   # value reference 0 each, of three types
                fmu.set([name], [value], time=0.0)
            assert fmu.call("getReal", [0]) == [1.5] and fmu.call("getInteger", [0]) == [6]
            assert fmu.call("getBoolean", [0]) == [True]
            again(fmu)
        assert fmu._slave is not None and fmu._parked is False   # the same instance throughout, reset
    finally:
        fmu.close()


def test_a_failing_set_is_reported_as_fmpys_call_reports_it(typed_fmu):
    """Typed refuses to set its Integer output `count` (fmi2Error): FMU.set's message is the one fmpy's
    setInteger gives through FMU.call (the FMU, the call, the time), and the instance is marked failed."""
    messages = []
    for how in ("set", "call"):
        fmu = FMU(typed_fmu, "refusing")
        fmu.instantiate(0.0, 1.0)
        try:
            with pytest.raises(CosimError) as e:
                if how == "set":
                    fmu.set(["scale", "count"], [2.0, 3], time=0.25)
                else:
                    fmu.call("setInteger", [fmu.variable("count").valueReference], [3], time=0.25)
            messages.append(str(e.value))
            assert fmu._failed
        finally:
            fmu.close()
    assert messages[0] == messages[1]
    assert messages[0].startswith("refusing: setInteger returned error at t = 0.25 s")


def test_a_scalar_writer_is_kept_and_writes_all_its_values_after_other_sets(typed_fmu):
    """A writer of scalars is the same function after a reset, and what it writes reads back after FMU.set has set
    values of the same variables and of another type in between."""
    fmu = kept(typed_fmu, "kept-writer")
    try:
        write = fmu.writer(["r", "n", "flag"])
        for k, values in enumerate(([0.5, 4, True], [-7.25, -9, False])):
            fmu.set(["r", "n", "inc", "flag"], [99.0, 99, 4, not values[2]], time=0.0)
            write(values)
            vr = {x: fmu.variable(x).valueReference for x in ("r", "n", "flag", "inc")}
            assert fmu.call("getReal", [vr["r"]]) == [values[0]]
            assert fmu.call("getInteger", [vr["n"], vr["inc"]]) == [values[1], 4]
            assert fmu.call("getBoolean", [vr["flag"]]) == [values[2]]
            again(fmu)
            assert fmu.writer(["r", "n", "flag"]) is write, k
        assert fmu.writer(["n", "r"]) is not write
    finally:
        fmu.close()


def test_a_writer_of_an_arrays_element_is_made_anew_with_the_array_as_held(wide3):
    """Wide3's u is a Float64[2]: a writer of u[2] alone sets u whole, u[1] as FMU.set last held it, so it is not
    kept: after a reset and a set of u[1], the next run's writer writes the new u[1] beside its u[2]."""
    fmu = kept(wide3, "kept-array")
    try:
        u = [fmu.variable("u").valueReference]
        for first in (3.0, -4.5):
            fmu.set(["u[1]"], [first], time=0.0)
            write = fmu.writer(["u[2]"])
            write([0.75])
            assert fmu.call("getFloat64", u, nValues=2) == [first, 0.75]
            again(fmu)
        assert fmu.writer(["u[2]"]) is not fmu.writer(["u[2]"])
    finally:
        fmu.close()


def test_runs_of_one_system_in_turn_equal_fresh_systems_runs(typed_fmu, tmp_path):
    """Two Typed instances connected in every type, run in turn with other parameters (an instance's all, then
    none of its own) and couplings: each run equals, to the bit, the run of a system made for it, with the same
    units and unrecorded outputs, though the previous run's Results were changed by their reader. (Typed's reset
    is incomplete: its instances are made anew; tests/test_reuse.py runs the project's FMUs reset in turn.)"""
    (tmp_path / "n.csv").write_text("time,value\n0,1\n0.5,1\n0.5,3\n")

    def system(parameters):
        return CoSimulation({"a": typed_fmu, "b": typed_fmu},
                            [("a.count", "b.n"), ("a.on", "b.flag"), ("a.level", "b.mode"), ("a.r_sum", "b.r")],
                            signals={"a.n": {"type": "table", "file": "n.csv"},
                                     "a.flag": {"type": "step", "time": 0.2, "initial": 0, "final": 1},
                                     "a.mode": {"type": "constant", "value": 3}, "a.r": {"type": "constant", "value": 1}},
                            parameters=parameters, folder=tmp_path)
    kept = system(None)
    turns = [({"a.label": "left", "b.inc": 2, "a.inc": "-1", "a.scale": 0.5}, "gauss-seidel"),
             ({"b.inc": 3}, "jacobi"), ({"a.inc": 4, "b.scale": 2.0}, "gauss-seidel"), ({}, "jacobi")]
    try:
        previous = None
        for parameters, coupling in turns:
            kept.parameters = kept.checked(parameters)
            ours = kept.run(0.1, 1.0, coupling=coupling)
            theirs = system(parameters).run(0.1, 1.0, coupling=coupling)
            assert ours.names() == theirs.names() and ours.units == theirs.units
            assert ours.unrecorded == theirs.unrecorded == ["a.name", "b.name"]
            for name in theirs.names():
                assert np.array_equal(ours[name].view(np.uint64), theirs[name].view(np.uint64)), (coupling, name)
            assert previous is None or not np.array_equal(ours["b.count"], previous)
            previous = ours["b.count"]
            ours.units.clear()   # the reader's to change: the next run's are its own
            ours.unrecorded.append("x")
    finally:
        kept.close()


def test_checked_values_are_kept_by_type_and_exact_text(typed_fmu, monkeypatch):
    """checked() keeps what it made of a plain value: -0.0 after 0.0 keeps its sign, True for an Integer after 1
    is refused, an Integer given to a Real is a float, a refused value is refused again, and the kept ones are
    let go after CHECKED_KEPT of them."""
    from hydraulic_vsc.master import cosim
    monkeypatch.setattr(cosim, "CHECKED_KEPT", 3)
    sim = CoSimulation({"a": typed_fmu})
    assert math.copysign(1.0, sim.checked({"a.scale": 0.0})["a.scale"]) == 1.0
    assert math.copysign(1.0, sim.checked({"a.scale": -0.0})["a.scale"]) == -1.0
    assert sim.checked({"a.inc": 1}) == {"a.inc": 1} and type(sim.checked({"a.scale": 1})["a.scale"]) is float
    with pytest.raises(CosimError, match="inc is Integer: give a whole number"):
        sim.checked({"a.inc": True})
    for _ in range(2):
        with pytest.raises(CosimError, match="inc is Integer: give a whole number"):
            sim.checked({"a.inc": 1.5})
        with pytest.raises(CosimError, match="inc must be <= 5"):
            sim.checked({"a.inc": 6})
    assert sim.checked({"a.flag": True, "a.mode": "low"}) == {"a.flag": True, "a.mode": 2}
    assert len(sim._checked) <= 3
