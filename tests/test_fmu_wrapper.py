"""The FMU wrappers survive pythonfmu's Fatal path.

pythonfmu 0.7.0 turns an exception raised in a slave into fmi2Fatal and then releases the slave,
its class and its log queue twice: once in its exception handler and again in fmi2FreeInstance.
The dangling objects crash the host's garbage collector later, at random (seen in the test suite
and in a core dump). fmu_src/guard.py takes one reference each when an exception escapes.
"""
import gc
import sys

from hydraulic_vsc.master import FMU, CosimError


def exit_initialization(fmu):
    fmu.call("exitInitializationMode")


def released(fmu_dir, failing=exit_initialization, bad_parameter=False, expected=None):
    """References to (log queue, class, slave) that `failing` (exitInitializationMode; bad_parameter: with one)
    plus fmi2FreeInstance release; `expected`: the failure's message, None if the call must succeed."""
    fmu = FMU(fmu_dir / "VSCForceController.fmu", "probe")
    fmu.instantiate(0.0, 1.0)
    try:
        if bad_parameter:
            fmu.set(["K_sigma"], [0.0])
        fmu.call("enterInitializationMode")
        slave = next(o for o in gc.get_objects()
                     if type(o).__name__ == "VSCForceController" and getattr(o, "instance_name", "") == "probe")
        held = (slave.log_queue, type(slave), slave)   # our own references keep them countable
        def counts():   # the same expression before and after, with no garbage pending that could hold refs
            gc.collect()
            return [sys.getrefcount(o) for o in held]
        before = counts()
        try:
            failing(fmu)
            assert expected is None
        except CosimError as e:
            assert expected and expected in str(e)
        fmu._slave.fmi2FreeInstance(fmu._slave.component)   # the library stays loaded while we count
        fmu._slave.component = None
        return [b - a for b, a in zip(before, counts())]
    finally:
        fmu._slave.freeLibrary()
        fmu._slave = None
        fmu.free()


def test_fatal_releases_the_slave_once_like_a_normal_life_cycle(fmu_dir):
    assert released(fmu_dir) == [1, 1, 1]
    assert released(fmu_dir, bad_parameter=True, expected="K_sigma must be > 0") == [1, 1, 1]


def test_a_fatal_get_or_set_releases_the_slave_once_too(fmu_dir):
    """The calls of every step (getReal, setReal: the guard's wrappers of one and two arguments) keep the
    references on their Fatal path too: an Integer's value reference read or written as a Real."""
    def get(fmu):
        fmu.call("getReal", [fmu.variable("structure").valueReference])

    def put(fmu):
        fmu.call("setReal", [fmu.variable("structure").valueReference], [1.0])
    for failing in (get, put):
        assert released(fmu_dir, failing, expected="is not of type Real") == [1, 1, 1]
