"""The points of a sweep: its grid (the scenario's axes, those given, draws from its distributions) and the
check of every point before any run."""
import itertools
import math

from .. import api
from ..master import COUPLINGS, CosimError, check_time_grid, did_you_mean
from ..master.settings import check_loop_settings

RUN_OPTIONS = ("step", "stop_time", "coupling")


DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high")}


def draws(distributions, n, seed):
    """n points {name: value} drawn from {name: {"type": "normal", "mean", "std"} or {"type": "uniform",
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
    return [{name: float(values[i]) for name, values in columns.items()} for i in range(n)]


def grid(scenario, vary=None, sample=0, seed=0):
    """The list of points {axis: value}: the scenario's sweep (a grid {axis: [values]}, or a list of points)
    combined with the grid `vary`, whose axes replace those of the same name, and, with sample > 0, with
    that many draws from the scenario's distributions at each point."""
    vary = vary or {}
    base = scenario.sweep if isinstance(scenario.sweep, list) else \
        _product({k: v for k, v in scenario.sweep.items() if k not in vary})
    extra = _product(vary)
    points = [{**{k: v for k, v in p.items() if k not in vary}, **q} for p in base for q in extra]
    if sample:
        drawn = draws(scenario.distributions, sample, seed)
        points = [{**p, **d} for p in points for d in drawn]
    for name in {k for p in points for k in p}:
        if name not in RUN_OPTIONS and "." not in name:
            raise CosimError(f"sweep axis '{name}' must be INSTANCE.NAME or one of {', '.join(RUN_OPTIONS)}"
                             f"{did_you_mean(name, RUN_OPTIONS)}")
    if len({frozenset(p) for p in points}) > 1:
        raise CosimError("the points of a sweep must all set the same names")
    return points


def _product(axes):
    for name, values in axes.items():
        if not values:
            raise CosimError(f"sweep axis {name} has no values")
    return [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())]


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


def check_points(sc, fmus, parameters, points, drawn=()):
    """Fail in one line, before any run starts, on a bad name or value at any point of the grid, or of the
    distributions the points `drawn` come from. The system is built and checked once; the points differ only in
    their parameters and time grid."""
    check_loop_settings(sc.tolerance, sc.loop_tolerance, sc.loop_passes)
    system = None
    if drawn:
        system = api.system_of(sc, fmus)
        check_distributions(system, sc.distributions, drawn)
    for point in points:
        settings, options = split_point(point)
        check_time_grid(options.get("step", sc.step), sc.start_time, options.get("stop_time", sc.stop_time))
        system = system or api.system_of(sc, fmus)
        system.checked({**parameters, **settings})
    system.parameters = system.checked({**parameters, **split_point(points[0])[0]})   # all set the same names
    api.warn_unconnected(system)


def check_distributions(system, distributions, drawn):
    """Refuse a distribution that gives values its parameter does not take (its declared min and max, and the
    exclusive bounds of the project's FMUs): a uniform one whose low or high is out of range, even if no draw
    happens to fall there; a normal one if any of its draws is (a normal has no bounds: the draws decide)."""
    for name, spec in distributions.items():
        ends = ("low", "high") if spec["type"] == "uniform" else ()
        for end in ends:
            try:
                system.checked({name: spec[end]})
            except CosimError as e:
                raise CosimError(f"distribution of {name}: its {end} is out of range: {e}") from None
        for i, point in enumerate(drawn if not ends else ()):
            try:
                system.checked({name: point[name]})
            except CosimError as e:
                raise CosimError(f"distribution of {name}: draw {i + 1} of {len(drawn)} is out of range: {e} "
                                 f"(narrow the normal distribution, or make it uniform within the range)") from None
