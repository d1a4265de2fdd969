"""The wrappers' outputs, kept between changes (the controller evaluates its law once for the outputs read at a
step), are their models' driven directly, to the bit: after every input change, within a step too, every
step, a tunable parameter changed and a valve sticking, in both FMI editions."""
import math

import pytest

from hydraulic_vsc.master import FMU, CosimError


def opened(path, name, stepping):
    fmu = FMU(path, name)
    fmu.instantiate(0.0, 10.0)
    fmu.enter_initialization()
    if stepping:
        fmu.call("exitInitializationMode")
    return fmu

def controller_run(path, name, structure, steps=400, h=0.003):
    """[(the seven outputs)] of the controller FMU over `steps` exchanges of varied inputs, beside the same of
    the sampled controller driven directly (ForceController): both lists."""
    from hydraulic_vsc.controller import ControllerParameters, ForceController
    fmu = FMU(path, name)
    fmu.instantiate(0.0, 10.0)
    fmu.set(["structure"], [structure])
    fmu.enter_initialization()
    fmu.call("exitInitializationMode")
    ins, outs = ["F", "F_d", "v", "p_i", "p_o", "x"], fmu.names("output")
    write, read, step = fmu.writer(ins), fmu.reader(outs), fmu.stepper()
    law = ForceController(ControllerParameters(structure=structure))
    got, want = [], []
    try:
        for k in range(steps):
            sample = [900.0 * math.sin(0.02 * k), 1000.0 if k > 20 else 0.0, 0.01 * math.cos(0.05 * k),
                      1.0e7 + 1e5 * math.sin(0.03 * k), 8.0e6, 1e-4 * k]
            # a first guess, then the sample (as a loop's passes set them): each read follows its inputs
            for inputs in ([*sample[:2], 0.5 * sample[2], *sample[3:]], sample):
                write(inputs)
                got.append(read())
                F, F_d, v, p_i, p_o, x = inputs
                c = law.command(F, F_d, v, p_i, p_o)
                want.append([c.u, c.u_c, c.u_n, c.sigma, *law.observed(F, F_d, x)])
            if k % 7 == 3:   # a read again without a change: the kept outputs
                assert read() == got[-1]
            F, F_d, v, p_i, p_o, x = sample
            step(k * h, h)
            law.advance(h, F, F_d, v, p_i, p_o, x)
    finally:
        fmu.free()
    return got, want


@pytest.mark.parametrize("structure", [1, 2, 3])
def test_the_controller_fmu_gives_its_laws_outputs_to_the_bit(editions, structure):
    for model in ("VSCForceController", "VSCForceController3"):
        if model in editions:
            got, want = controller_run(editions[model], f"c-{model}-{structure}", structure)
            assert got == want, model


def test_the_plant_fmu_gives_its_models_outputs_to_the_bit_through_faults(editions):
    """Commands, a tunable parameter changed while stepping and the valve sticking and freed: the plant FMU's
    outputs, read after each set and each step, are the model's (its compiled kernel is the Python module
    to the bit, test_compiled)."""
    from hydraulic_vsc.plant import HydraulicActuator, PlantParameters
    for model in ("HydraulicActuator", "HydraulicActuator3"):
        if model not in editions:
            continue
        fmu = opened(editions[model], f"p-{model}", True)
        names = fmu.names("output")
        write, read, step = fmu.writer(["u"]), fmu.reader(names), fmu.stepper()
        plant = HydraulicActuator(PlantParameters())
        try:
            for k in range(300):
                if k == 100:
                    fmu.set(["p_s"], [0.6 * plant.params.p_s], time=k * 0.003)
                    plant.params.p_s *= 0.6
                    plant.retune()
                if k in (150, 200):
                    fmu.set(["valve_stuck"], [k == 150], time=k * 0.003)
                    plant.stuck = k == 150
                u = 0.4 * math.sin(0.05 * k)
                write([u])
                plant.set_command(u)
                assert read() == [plant.outputs[n] for n in names], (model, k)
                step(k * 0.003, 0.003)
                plant.advance(0.003)
                assert read() == [plant.outputs[n] for n in names], (model, k)
        finally:
            fmu.free()


def test_a_failing_get_still_fails_the_call(fmu_dir):
    """An invalid parameter found when the outputs are first read (the plant builds its model then) is an
    error of that getReal, as before the outputs were kept."""
    fmu = opened(fmu_dir / "HydraulicActuator.fmu", "bad", False)
    try:
        fmu.set(["beta"], [-1.0])
        with pytest.raises(CosimError, match="beta"):
            fmu.reader(["F"])()
    finally:
        fmu.free()
