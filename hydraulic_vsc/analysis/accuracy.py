"""The plant's accuracy against a tight reference: the test of the integrator, and the benchmark's data.

A run replays a command sequence, one value held per exchange step h, from the plant's initial state;
errors are per output, as a fraction of that output's range over the reference run.
"""
import numpy as np
from scipy.integrate import solve_ivp

from ..plant import HydraulicActuator, PlantParameters, derivatives, force

COLUMNS = ("F", "x", "v", "p_i", "p_o", "x_sp")


def commands(h, n, seed=1):
    """A command that changes every step: a 3 Hz sine plus uniform noise, |u| <= 0.5."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * h
    return 0.3 * np.sin(2 * np.pi * 3 * t) + 0.2 * rng.uniform(-1, 1, n)


def reference(us, h, valve_dynamics, p=None):
    """scipy's DOP853 (8th order) at rtol 1e-11, restarted at every command change.

    An explicit method of another order and implementation than the model's; Radau at rtol 1e-10
    gives the same reference to 1e-9 of each output's range (measured) but takes a minute here.
    """
    p = p or PlantParameters()
    y = [0.0, 0.0, p.p_s / 2, p.p_s / 2, 0.0]
    out = [list(y)]
    for u in us:
        if not valve_dynamics:
            y[4] = p.k_sp * u
        sol = solve_ivp(lambda t, s: derivatives(p, s, u, valve_dynamics), (0, h), y, method="DOP853",
                        rtol=1e-11, atol=[1e-14, 1e-12, 1e-4, 1e-4, 1e-16])
        y = list(sol.y[:, -1])
        out.append(list(y))
    out = np.array(out)
    return np.column_stack([force(p, out[:, 2], out[:, 3]), out])


def run_model(us, h, valve_dynamics, tolerance=1e-6, p=None):
    """The project's plant module replaying the commands."""
    m = HydraulicActuator(p or PlantParameters(), valve_dynamics=valve_dynamics, tolerance=tolerance)
    rows = []
    for u in [*us, None]:
        o = m.outputs
        rows.append([o[c] for c in COLUMNS])
        if u is not None:
            m.set_command(u)
            m.advance(h)
    return np.array(rows)


def errors(got, ref, valve_dynamics):
    """Worst error of each output as a fraction of its range; a static spool (k_sp u) is not compared."""
    cols = [0, 1, 2, 3, 4] if valve_dynamics else [0, 1, 2, 3]
    return np.abs(got[:, cols] - ref[:, cols]).max(axis=0) / np.ptp(ref[:, cols], axis=0)
