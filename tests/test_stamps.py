"""A wrapper's declarations and variables are made once per class and copied for its later instances (pythonfmu
makes a new Python object at every reset, fmu_src/stamps.py): each instance still has its own variables, and
other arguments make them anew."""
import random

import pytest
from pythonfmu import Real
from pythonfmu.enums import Fmi2Causality

from hydraulic_vsc.fmu_src.stamps import copy_of, once
from test_access import GET, SET, opened, refs


class Owner:
    pass


def test_the_same_arguments_give_what_was_made_other_arguments_make_it_anew():
    made = []

    def make(*arguments):
        made.append(arguments)
        return object()
    first = once(Owner(), "thing", 0, make, "a", 1.0)
    assert once(Owner(), "thing", 0, make, "a", 1.0) is first and made == [("a", 1.0)]
    assert once(Owner(), "thing", 1, make, "a", 1.0) is not first   # another place
    changed = once(Owner(), "thing", 0, make, "a", 2.0)
    assert changed is not first and len(made) == 3
    assert once(Owner(), "thing", 0, make, "a", 2.0) is changed


def test_a_copied_variable_shares_no_state_with_its_original():
    original = Real("K_sigma", causality=Fmi2Causality.parameter, start=700.0, description="gain")
    copy = copy_of(original)
    copy.getter, copy.value_reference, copy.start = (lambda: 1.0), 7, 800.0
    assert (original.getter, original.value_reference, original.start) == (None, None, 700.0)
    assert (copy.name, copy.causality, copy.description, copy.start) == ("K_sigma", original.causality, "gain", 800.0)


def test_a_later_instance_takes_the_first_ones_declarations_and_copies_of_its_variables():
    from pythonfmu import Fmi2Slave

    from hydraulic_vsc.fmu_src.fmi2 import Edition
    from hydraulic_vsc.fmu_src.VSCForceController import VSCForceController

    class Controller(VSCForceController, Edition, Fmi2Slave):
        pass
    first, later = Controller(instance_name="first"), Controller(instance_name="later")
    assert list(first.declared) == list(later.declared) and len(first.declared) > 30
    assert all(first.declared[n] is later.declared[n] for n in first.declared)
    pairs = list(zip(first.vars.values(), later.vars.values()))
    assert all(a.name == b.name and a.value_reference == b.value_reference for a, b in pairs)
    assert not any(a is b or a.getter is b.getter for a, b in pairs)


@pytest.mark.parametrize("model", ["VSCForceController", "VSCForceController3", "HydraulicActuator",
                                   "HydraulicActuator3"])
def test_instances_made_one_after_another_keep_their_own_values(editions, model):
    """Three instances of one FMU in one process, the later ones made from the first's declarations: each
    Real parameter set to another value in each reads back its own, and a reset instance reads its start."""
    if model not in editions:
        pytest.skip("no pythonfmu3")
    fmus = [opened(editions[model], f"own-{model}-{i}") for i in range(3)]
    try:
        get, put = GET[fmus[0].fmi3], SET[fmus[0].fmi3]
        names = [n for n in fmus[0].names("parameter") if fmus[0].variable(n).type in ("Real", "Float64")]
        starts = fmus[0].call(get, refs(fmus[0], names))
        rng = random.Random(5)
        values = [[rng.uniform(1.0, 2.0) * (abs(s) or 1.0) for s in starts] for _ in fmus]
        for fmu, vals in zip(fmus, values):
            fmu.call("reset")
            fmu.call(put, refs(fmu, names), vals)
        for fmu, vals in zip(fmus, values):
            assert fmu.call(get, refs(fmu, names)) == vals
        fmus[1].call("reset")
        assert fmus[1].call(get, refs(fmus[1], names)) == starts
        assert fmus[2].call(get, refs(fmus[2], names)) == values[2]
    finally:
        for fmu in fmus:
            fmu.free()
