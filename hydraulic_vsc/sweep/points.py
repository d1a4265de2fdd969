"""The points of a sweep: its grid (the scenario's axes, those given, draws from its distributions), made as
the runs ask for them, and the check of every point before any run."""
import math
from collections.abc import Sequence

from .. import api
from ..master import COUPLINGS, CosimError, check_time_grid, did_you_mean
from ..master.settings import check_loop_settings
from ..master.typed import family

RUN_OPTIONS = ("step", "stop_time", "coupling")


DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high")}


class Draws(Sequence):
    """n points {name: value}, held as one numpy column a name (8 bytes a value)."""

    def __init__(self, columns, n):
        self.columns, self.n = columns, n

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return {name: float(values[i]) for name, values in self.columns.items()}


class Axis(Sequence):
    """The points {name: value} of one axis of a grid."""

    def __init__(self, name, values):
        self.name, self.values = name, tuple(values)   # its own: a caller's list changed later changes no run

    def __len__(self):
        return len(self.values)

    def __getitem__(self, i):
        return {self.name: self.values[i]}


class Points(Sequence):
    """The product of `factors` (sequences of points {name: value}, the last varying fastest), each point made
    when it is asked for: a grid of 10^6 draws holds their columns, not 10^6 dicts. A point's names come in
    the factors' order; a name a later factor gives again keeps its place and takes the later value. drawn: the
    draws from the distributions (Draws), the last factor, or None."""

    def __init__(self, factors, drawn=None):
        self.drawn = drawn
        self.factors = [*factors, drawn] if drawn is not None else list(factors)
        self.sizes = [len(f) for f in self.factors]
        self.n = math.prod(self.sizes)

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if not -self.n <= i < self.n:
            raise IndexError(f"point {i} of {self.n}")
        i %= self.n
        parts = []
        for factor, size in zip(reversed(self.factors), reversed(self.sizes)):
            i, j = divmod(i, size)
            parts.append(factor[j])
        point = {}
        for part in reversed(parts):
            point.update(part)
        return point

    def __eq__(self, other):
        return isinstance(other, Sequence) and len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None

    def undrawn(self):
        """The points without the draws from the distributions (these points' own product)."""
        return Points(self.factors[:-1]) if self.drawn is not None else self


def draws(distributions, n, seed):
    """n points {name: value} (Draws) drawn from {name: {"type": "normal", "mean", "std"} or {"type": "uniform",
    "low", "high"}} with numpy's generator seeded by `seed`: the same seed, the same draws."""
    import numpy as np
    if not distributions:
        raise CosimError("--sample needs the scenario's 'distributions' ({\"plant.beta\": {\"type\": \"normal\", "
                         "\"mean\": 689e6, \"std\": 3e7}, ...})")
    rng = np.random.default_rng(seed)
    columns = {}
    for name, spec in distributions.items():
        if "." not in name:
            raise CosimError(f"distribution '{name}': name a parameter as INSTANCE.NAME, e.g. plant.beta")
        kind = spec.get("type") if isinstance(spec, dict) else None
        if kind not in DISTRIBUTIONS or set(spec) != {"type", *DISTRIBUTIONS[kind]}:
            raise CosimError(f"distribution of {name}: give type normal (mean, std) or uniform (low, high), "
                             f"got {spec!r}")
        a, b = (spec[k] for k in DISTRIBUTIONS[kind])
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (a, b)) \
                or (kind == "normal" and b < 0) or (kind == "uniform" and b < a):
            raise CosimError(f"distribution of {name}: {DISTRIBUTIONS[kind]} must be finite numbers, "
                             f"{'std >= 0' if kind == 'normal' else 'low <= high'} (got {a!r}, {b!r})")
        columns[name] = rng.normal(a, b, n) if kind == "normal" else rng.uniform(a, b, n)
    return Draws(columns, n)


def grid(scenario, vary=None, sample=0, seed=0):
    """The points {axis: value} (Points): the scenario's sweep (a grid {axis: [values]}, or a list of points)
    combined with the grid `vary`, whose axes replace those of the same name, and, with sample > 0, with
    that many draws from the scenario's distributions at each point."""
    vary = vary or {}
    if isinstance(scenario.sweep, list):
        factors = [[{k: v for k, v in p.items() if k not in vary} for p in scenario.sweep]]
    else:
        factors = _axes({k: v for k, v in scenario.sweep.items() if k not in vary})
    factors += _axes(vary)
    points = Points(factors, draws(scenario.distributions, sample, seed) if sample else None)
    for name in {k for factor in factors for p in factor for k in p}:
        if name not in RUN_OPTIONS and "." not in name:
            raise CosimError(f"sweep axis '{name}' must be INSTANCE.NAME or one of {', '.join(RUN_OPTIONS)}"
                             f"{did_you_mean(name, RUN_OPTIONS)}")
    drawn = set(points.drawn.columns) if points.drawn is not None else set()   # a draw may give a name a point lacks
    if isinstance(scenario.sweep, list) and len({frozenset(p) | drawn for p in factors[0]}) > 1:
        raise CosimError("the points of a sweep must all set the same names")
    return points


def _axes(axes):
    made = [Axis(name, values) for name, values in axes.items()]
    for axis in made:
        if not axis.values:
            raise CosimError(f"sweep axis {axis.name} has no values")
    return made


def split_point(point):
    """(parameter values, run options) of a grid point, run options converted and checked."""
    options = {}
    for name in RUN_OPTIONS:
        if name not in point:
            continue
        value = point[name]
        if name == "coupling":
            if value not in COUPLINGS:
                raise CosimError(f"coupling must be one of {', '.join(COUPLINGS)} (got {value!r})")
        else:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise CosimError(f"{name} must be a number (got {value!r})") from None
        options[name] = value
    return {k: v for k, v in point.items() if k not in RUN_OPTIONS}, options


def check_points(sc, fmus, parameters, points):
    """Fail in one line, before any run starts, on a bad name or value at any point of the grid (Points), or of
    the distributions its draws come from. The system is built and checked once; the points differ only in
    their parameters and time grid. A point of each undrawn point with the first draw stands for all its draws,
    which check_distributions checks."""
    check_loop_settings(sc.tolerance, sc.loop_tolerance, sc.loop_passes)
    system = api.system_of(sc, fmus)
    first = {}
    if points.drawn is not None:
        check_distributions(system, sc.distributions, points.drawn)
        first = points.drawn[0]
    for point in points.undrawn():
        settings, options = split_point({**point, **first})
        check_time_grid(options.get("step", sc.step), sc.start_time, options.get("stop_time", sc.stop_time))
        system.checked({**parameters, **settings})
    system.parameters = system.checked({**parameters, **split_point(points[0])[0]})   # all set the same names
    api.warn_unconnected(system)


def check_distributions(system, distributions, drawn):
    """Refuse a distribution that gives values its parameter does not take (its declared min and max, and the
    exclusive bounds of the project's FMUs): a uniform one whose low or high is out of range, even if no draw
    happens to fall there; any one of whose draws (Draws) is (a normal has no bounds: the draws decide)."""
    for name, spec in distributions.items():
        normal = spec["type"] == "normal"
        for end in () if normal else ("low", "high"):
            try:
                system.checked({name: spec[end]})
            except CosimError as e:
                raise CosimError(f"distribution of {name}: its {end} is out of range: {e}") from None
        wrong = _first_wrong(system, name, drawn.columns[name])
        if wrong is not None:
            i, e = wrong
            hint = " (narrow the normal distribution, or make it uniform within the range)" if normal else ""
            raise CosimError(f"distribution of {name}: draw {i + 1} of {len(drawn)} is out of range: {e}{hint}")


def _first_wrong(system, name, column):
    """(index, CosimError) of the first of the draws `column` that the parameter `name` does not take, or None.
    A Real takes an interval of values: if it takes the least and the greatest draw, it takes them all."""
    try:
        for value in (column.min(), column.max()):
            system.checked({name: float(value)})
        if family(system.variable(name)) == "Real":
            return None
    except CosimError:
        pass
    for i, value in enumerate(column):
        try:
            system.checked({name: float(value)})
        except CosimError as e:
            return i, e
    return None
