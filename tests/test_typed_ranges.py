"""Whole numbers are checked against their type's width before they reach an FMU: ctypes wraps a value
outside it silently (2**31 into an FMI 2.0 Integer arrives as -2**31, 300 into a UInt8 as 44)."""
import re
from pathlib import Path

import pytest
from fmpy.model_description import ModelVariable

from hydraulic_vsc import yardstick
from hydraulic_vsc.master import CoSimulation, CosimError
from hydraulic_vsc.master.typed import check_number, parse_value

HERE = Path(__file__).parent
WIDTHS = {"Int8": (-128, 127), "UInt8": (0, 255), "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
          "Integer": (-2**31, 2**31 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
          "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}


@pytest.fixture(scope="module")
def typed_fmu(tmp_path_factory):
    return yardstick.build("Typed", tmp_path_factory.mktemp("ranges"), HERE / "fmus_c")


@pytest.mark.parametrize("kind", list(WIDTHS))
def test_each_whole_number_type_takes_its_range_and_nothing_beyond(kind):
    # FMI 3.0's Int32 is named Integer inside the master (typed.FMI3_AS_FMI2); its range is the same
    var = ModelVariable(name="k", type="Integer" if kind == "Int32" else kind, causality="parameter",
                        variability="tunable")
    lo, hi = WIDTHS[kind]
    assert parse_value(lo, var) == lo and parse_value(str(hi), var) == hi
    for wrong in (lo - 1, hi + 1):
        with pytest.raises(ValueError, match=rf"^k is \w+ \({lo} to {hi}\): give a whole number in that range"):
            parse_value(wrong, var)
    # a signal's values are floats: beyond the range by more than a float's rounding at 2**63
    for wrong in (lo - max(1, -lo), hi + hi + 1):
        with pytest.raises(ValueError, match=re.escape(f"its signal's values must be in that range "
                                                       f"(got {float(wrong)!r})")):
            check_number(float(wrong), var)
    check_number(float(lo), var)


def test_a_uint8_given_300_and_a_float32_beyond_its_range_are_refused():
    with pytest.raises(ValueError, match=r"^b is UInt8 \(0 to 255\)"):
        parse_value(300, ModelVariable(name="b", type="UInt8", causality="input", variability="discrete"))
    f = ModelVariable(name="f", type="Float32", causality="parameter", variability="tunable")
    assert parse_value(3e38, f) == 3e38
    with pytest.raises(ValueError, match=r"^f is Float32 \(magnitude up to 3.4028235e\+38\)"):
        parse_value(-1e39, f)


@pytest.mark.parametrize("kw,message", [
    (dict(parameters={"a.n": 2**31}), r"^a.n is Integer \(-2147483648 to 2147483647\): give a whole number"),
    (dict(signals={"a.n": {"type": "constant", "value": 2**31}}),
     r"^signal a.n: a.n is Integer \(-2147483648 to 2147483647\): its signal's values must be in that range"),
    (dict(signals={"a.n": {"type": "step", "time": 0.5, "initial": 0, "final": -2**31 - 1}}), "in that range"),
    (dict(events=[{"time": 0.5, "set": {"a.inc": 2**32}}]), r"^event at t = 0.5 s: a.inc is Integer \("),
    (dict(inputs={"a": "big.csv"}), r"^inputs of a: big.csv, column n: n is Integer \(-2147483648 to 2147483647\)"),
])
def test_the_typed_fmu_refuses_integers_beyond_32_bits(typed_fmu, tmp_path, kw, message):
    """The reviewer's case: 2**31 into Typed's n was recorded as 2147483648 while the FMU got -2**31."""
    (tmp_path / "big.csv").write_text(f"time,n\n0,1\n0.5,{2**31}\n")
    with pytest.raises(CosimError, match=message):
        CoSimulation({"a": typed_fmu}, folder=tmp_path, **kw)


def test_the_edges_of_the_range_reach_the_fmu_unchanged(typed_fmu, tmp_path):
    """-2**31 and 2**31 - 1 are what the FMU receives: its count (+= inc n per step) shows them."""
    sim = CoSimulation({"a": typed_fmu}, signals={"a.n": {"type": "step", "time": 0.05, "initial": -2**31,
                                                            "final": 2**31 - 1}},
                       parameters={"a.inc": 1})
    res = sim.run(0.1, 0.3)
    assert list(res["a.n"]) == [-2**31, 2**31 - 1, 2**31 - 1, 2**31 - 1]
    assert list(res["a.count"]) == [0, -2**31, -1, 2**31 - 2]
