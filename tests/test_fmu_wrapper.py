"""The FMU wrappers survive pythonfmu's Fatal path.

pythonfmu 0.7.0 turns an exception raised in a slave into fmi2Fatal and then releases the slave,
its class and its log queue twice: once in its exception handler and again in fmi2FreeInstance.
The dangling objects crash the host's garbage collector later, at random (seen in the test suite
and in a core dump). fmu_src/guard.py takes one reference each when an exception escapes.
"""
import gc
import sys

from hydraulic_vsc.master import FMU, CosimError


def released(fmu_dir, fail):
    """References to (log queue, class, slave) that exitInitializationMode plus fmi2FreeInstance release."""
    fmu = FMU(fmu_dir / "VSCForceController.fmu", "probe")
    fmu.instantiate(0.0, 1.0)
    try:
        if fail:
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
            fmu.call("exitInitializationMode")
        except CosimError as e:
            assert fail and "K_sigma must be > 0" in str(e)
        fmu._slave.fmi2FreeInstance(fmu._slave.component)   # the library stays loaded while we count
        fmu._slave.component = None
        return [b - a for b, a in zip(before, counts())]
    finally:
        fmu._slave.freeLibrary()
        fmu._slave = None
        fmu.free()


def test_fatal_releases_the_slave_once_like_a_normal_life_cycle(fmu_dir):
    assert released(fmu_dir, fail=False) == [1, 1, 1]
    assert released(fmu_dir, fail=True) == [1, 1, 1]
