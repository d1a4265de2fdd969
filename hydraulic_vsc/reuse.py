"""Which FMU instances a sweep's workers keep from run to run, reset (fmi2Reset, fmi3Reset) instead of made anew,
and the check an FMU of another tool passes first.

A reset skips the instantiation (for a pythonfmu FMU: loading its class, its variables, a few kB that
pythonfmu never gives back), which is most of a short run's cost. It is only worth having if it changes no
number: the project's FMUs' resets are complete (their wrappers' state is all in the Python object that
pythonfmu's reset makes anew; tests/test_reuse.py holds them to fresh runs bit for bit). Another tool's reset
may forget something, so with reuse "all" the sweep first runs its first point on fresh instances and again
after a reset, and keeps resetting only if the two are equal to the bit.
"""
import numpy as np

from . import api, build as builder
from .master import CosimError

MODES = ("project", "all", "none")


def project_instances(fmus):
    """The instances whose FMU ({instance: path}) is one of the project's own, of either FMI version, named in the
    scenario or given by the path of a file built here (build.is_project_fmu)."""
    return {inst for inst, path in fmus.items() if builder.is_project_fmu(path)}


def reusable(sc, fmus, parameters, first, mode="project", isolated=False, say=None):
    """The instances a sweep's workers reset between runs (a frozenset of names). first: (settings, run
    options) of the sweep's first run, for the check; None when no run is left. isolated FMUs (in processes
    of their own) are made anew each run. say(message) tells why another tool's FMUs are not reset."""
    if mode not in MODES:
        raise CosimError(f"reuse must be one of {', '.join(MODES)} (got {mode!r})")
    if mode == "none" or isolated or first is None:
        return frozenset()
    own = project_instances(fmus)
    if mode == "project" or own == set(sc.fmus):
        return frozenset(own)
    problem = check(sc, fmus, parameters, *first)
    if problem is None:
        return frozenset(sc.fmus)
    if say:
        others = ", ".join(f"{i} ({fmus[i].name})" for i in sc.fmus if i not in own)
        say(f"instances of {others} are made anew for every run: {problem}")
    return frozenset(own)


def check(sc, fmus, parameters, settings, options):
    """None if a run of the system after resetting all its instances equals, to the bit, the same run on
    fresh instances; else what differed or failed."""
    system = api.system_of(sc, fmus)
    runs = []
    try:
        system.parameters = system.checked({**parameters, **settings})
        system.keep_instances(sc.fmus)
        for _ in range(2):
            runs.append(api.run_system(system, sc, options.get("step"), options.get("stop_time"),
                                       options.get("coupling")))
    except CosimError as e:   # RunFailed too: a run that fails proves nothing either way
        return f"the {'run after a reset' if runs else 'fresh run'} of the first point failed ({e})"
    finally:
        system.close()
    return difference(*runs)


def difference(fresh, after):
    """None if the two runs' results are equal to the bit, else where they first differ."""
    if fresh.names() != after.names() or len(fresh.time) != len(after.time):
        return "a run after a reset recorded other columns or rows than a fresh run"
    for name in fresh.names():
        a, b = (np.ascontiguousarray(r[name]) for r in (fresh, after))
        if a.dtype != b.dtype:
            return f"a run after a reset recorded {name} as {b.dtype}, a fresh run as {a.dtype}"
        # floats by their bits (NaN equals NaN, -0.0 does not equal 0.0); Int64, UInt64 as they are
        bad = np.flatnonzero(a.view(np.uint64) != b.view(np.uint64) if a.dtype == np.float64 else a != b)
        if len(bad):
            k = bad[0]
            return (f"a run after a reset differs from a fresh run ({name} at t = {fresh.time[k]:.6g} s: "
                    f"{float(a[k])!r} fresh, {float(b[k])!r} after the reset)")
    return None
