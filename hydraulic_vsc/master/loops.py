"""Algebraic loops of the stepping loop: FMUs whose direct-feedthrough connections form a cycle, visited in turn
at an exchange point until the values on their connections settle."""
import math
from typing import NamedTuple

from .errors import CosimError
from .typed import family

# a loop's pass that changes its values by no more than this (relative) is at its solution as far as float64
# arithmetic resolves it: the ratio of two such changes is rounding noise, not the loop's contraction
ROUNDING = 1e-14


class Loop(NamedTuple):
    """An algebraic loop: its members' ports, visited in turn until the values on its connections settle."""
    description: str
    ports: list
    watched: list       # column indices of the loop's connection sources
    scales: list        # for each: its nominal value (1 if none is declared), the floor of the relative test
    extrapolate: bool   # all of them Real: Aitken steps between passes (aitken)


def make(stage, ports, index, system):
    """The Loop of a Stage: the columns its connections carry, and the floor of each one's relative test."""
    columns = list(index)
    watched = sorted({index[source] for source, _ in stage.connections})
    scales = []
    for i in watched:
        nominal = getattr(system.variable(columns[i]), "nominal", None)
        scales.append(abs(float(nominal)) if nominal not in (None, "") and float(nominal) != 0 else 1.0)
    real = all(family(system.variable(columns[i])) == "Real" for i in watched)
    return Loop(stage.describe(), ports, watched, scales, real)


def visit(run, loop, t, every=False):
    """One pass over the loop's members: each takes its inputs from the current values and is read again.
    A member whose inputs are those it has is skipped (at one time point its outputs, as read, cannot
    change), unless `every`: after an extrapolation the values it would keep are not its outputs."""
    values = run.values
    for p in loop.ports:
        new = [values[s] if s.__class__ is int else s(t) for s in p.sources]
        if not every and new == [values[i] for i in p.inputs]:
            continue
        p.write(new)
        for i, v in zip(p.inputs, new):
            values[i] = v
        if p.read:
            run.read(p, t)


def solve(run, loop, t, tolerance, passes):
    """Iterate the loop until the estimated error of the values on its connections is within `tolerance`
    (relative to each value, or to its nominal value if larger); the number of passes it took.

    With c the largest relative change of a pass and q the ratio of two successive passes' changes
    (the loop's contraction), the error left is about c q / |1 - q| (exact for a linear loop of one
    eigenvalue q > 0, an upper bound for q < 0); a pass that changes nothing beyond rounding
    (ROUNDING) is done. Every second pass of plain iteration is followed by a vector Aitken step (Irons
    and Tuck) on a loop of Real connections: exact for a linear loop, it also finds the solution of one
    whose plain iteration would diverge (|q| > 1), and makes |q| near 1 cost a few passes, not thousands."""
    values, watched, scales = run.values, loop.watched, loop.scales
    origin = [values[i] for i in watched]   # where the two passes before an extrapolation start
    trail, last, q, every = [origin], None, None, False
    for done in range(1, passes + 1):
        before = trail[-1]
        visit(run, loop, t, every)
        now = [values[i] for i in watched]
        change = max((abs(a - b) / max(abs(a), abs(b), s) for a, b, s in zip(now, before, scales)), default=0.0)
        if last is not None and last > 0:   # two passes of plain iteration in a row
            q = change / last
        if change <= min(tolerance, ROUNDING) or (q is not None and q != 1.0
                                                   and change * q / abs(1.0 - q) <= tolerance):
            return done
        trail.append(now)
        last, every = change, False
        if len(trail) == 3 and loop.extrapolate:
            guess = aitken(trail, scales)
            if guess is not None:
                for i, v in zip(watched, guess):
                    values[i] = v
                trail, last, every = [guess], None, True
                continue
        if len(trail) == 3:
            trail = trail[1:]
    raise CosimError(f"algebraic loop {loop.description} did not converge at t = {t:.6g} s: a relative "
                     f"change of {change:.3g} after {passes} passes (tolerance {tolerance:g})")


def aitken(trail, scales):
    """The vector Aitken (Irons-Tuck) extrapolation of x0, x1 = G(x0), x2 = G(x1): x2 - theta (x2 - x1), theta
    = <d2, d2 - d1> / |d2 - d1|^2, each value weighted by 1 / max(|x2|, its scale); None where it is not
    defined (d2 = d1: no contraction to extrapolate) or not finite."""
    x0, x1, x2 = trail
    w = [1.0 / max(abs(c), s) for c, s in zip(x2, scales)]
    d2 = [(c - b) * wi for b, c, wi in zip(x1, x2, w)]
    dd = [(c - 2 * b + a) * wi for a, b, c, wi in zip(x0, x1, x2, w)]
    norm = sum(v * v for v in dd)
    if not norm > 0:
        return None
    theta = sum(a * b for a, b in zip(d2, dd)) / norm
    guess = [c - theta * (c - b) for b, c in zip(x1, x2)]
    return guess if math.isfinite(theta) and all(map(math.isfinite, guess)) else None
