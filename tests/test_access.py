"""The project's FMUs read and write their floating-point variables from tables (fmu_src/access.py), in both
editions, through real FMI calls: what is set reads back to the bit, in any order and mixed with outputs, and
a value reference of another type or of none is refused as pythonfmu refuses it (a Fatal call)."""
import random

import pytest

from hydraulic_vsc.fmu_src.access import KEPT
from hydraulic_vsc.master import FMU, CosimError

GET = {False: "getReal", True: "getFloat64"}
SET = {False: "setReal", True: "setFloat64"}
FLOAT = {False: "Real", True: "Float64"}


def opened(path, name):
    fmu = FMU(path, name)
    fmu.instantiate(0.0, 10.0)
    fmu.enter_initialization()
    fmu.call("exitInitializationMode")
    return fmu


def refs(fmu, names):
    return [fmu.variable(n).valueReference for n in names]


@pytest.mark.parametrize("model", ["VSCForceController", "VSCForceController3"])
def test_values_set_read_back_to_the_bit_in_any_order(editions, model):
    """The controller's six inputs set in one call, in a shuffled order, then read back in others, with its
    outputs among them (evaluated from those inputs) and a reference twice."""
    if model not in editions:
        pytest.skip("no pythonfmu3")
    fmu = opened(editions[model], f"rw-{model}")
    rng = random.Random(7)
    try:
        get, put = GET[fmu.fmi3], SET[fmu.fmi3]
        ins, outs = ["F", "F_d", "v", "p_i", "p_o", "x"], fmu.names("output")
        for k in range(20):
            names = rng.sample(ins, len(ins))
            values = [rng.uniform(-1.0, 1.0) * 10.0 ** rng.randint(-6, 7) for _ in names]
            fmu.call(put, refs(fmu, names), values)
            order = rng.sample(names + outs, len(names + outs)) + names[:1]
            got = dict(zip(order, fmu.call(get, refs(fmu, order))))
            assert [got[n] for n in names] == values, k
            assert fmu.call(get, refs(fmu, outs)) == [got[n] for n in outs], k
            assert fmu.call(get, refs(fmu, order[::-1]))[::-1] == [got[n] for n in order], k
    finally:
        fmu.free()


@pytest.mark.parametrize("model", ["HydraulicActuator", "HydraulicActuator3"])
@pytest.mark.parametrize("call, name, problem", [("get", "valve_dynamics", "not of type"),
                                                 ("set", "valve_dynamics", "not of type"),
                                                 ("get", None, "KeyError"),
                                                 ("set", None, "KeyError")])
def test_a_reference_of_another_type_or_of_none_is_refused(editions, model, call, name, problem):
    """A Boolean's value reference (valve_dynamics), after a good one, or a reference the FMU does not have:
    the call fails (pythonfmu's Fatal) with pythonfmu's message, in FMI 2.0 and 3.0."""
    if model not in editions:
        pytest.skip("no pythonfmu3")
    fmu = opened(editions[model], f"bad-{model}-{call}-{name}")
    try:
        bad = fmu.variable(name).valueReference if name else 10 ** 6
        vrs = [fmu.variable("u").valueReference, bad]
        if problem == "not of type":
            problem = f"valueReference={bad} is not of type {FLOAT[fmu.fmi3]}"
        with pytest.raises(CosimError, match=problem):
            if call == "get":
                fmu.call(GET[fmu.fmi3], vrs)
            else:
                fmu.call(SET[fmu.fmi3], vrs, [0.25, 1.0])
    finally:
        fmu.free()


@pytest.mark.parametrize("model", ["VSCForceController", "VSCForceController3", "RigSensor", "RigSensor3"])
def test_a_set_made_at_once_reads_as_one_made_value_by_value(editions, model):
    """Two instances: one is set all its inputs in one call (in order, then shuffled) and read all its outputs
    in one call, the other set and read one value a call; after every set both read the same outputs, to the
    bit, and different ones from before the set (the outputs are made anew from the new inputs)."""
    if model not in editions:
        pytest.skip("no pythonfmu3")
    whole, single = (opened(editions[model], f"{how}-{model}") for how in ("whole", "single"))
    rng = random.Random(11)
    try:
        get, put = GET[whole.fmi3], SET[whole.fmi3]
        ins = whole.names("input")
        outs = whole.names("output")
        before = None
        for k in range(12):
            names = ins if k % 2 == 0 else rng.sample(ins, len(ins))
            values = [rng.uniform(0.2, 1.0) * 10.0 ** rng.randint(-3, 7) for _ in names]
            whole.call(put, refs(whole, names), values)
            for name, value in zip(names, values):
                single.call(put, refs(single, [name]), [value])
            got = whole.call(get, refs(whole, outs))
            assert got == [single.call(get, refs(single, [n]))[0] for n in outs], k
            assert got != before, k
            before = got
    finally:
        whole.free()
        single.free()


def test_more_sets_of_references_than_are_kept_read_right(editions):
    """A host asking for more sets of variables than a slave keeps the calls of: every set still reads what
    its variables read one at a time."""
    fmu = opened(editions["HydraulicActuator"], "many-sets")
    try:
        outs = fmu.names("output")
        rng = random.Random(3)
        for k in range(3 * KEPT):
            names = rng.sample(outs, rng.randint(2, len(outs)))
            assert fmu.call("getReal", refs(fmu, names)) == [fmu.call("getReal", refs(fmu, [n]))[0]
                                                             for n in names], k
    finally:
        fmu.free()
