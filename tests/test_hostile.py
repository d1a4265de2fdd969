"""Hostile input, property-based (hypothesis): scenario files and CLI values either load, with the checks
passed, or give a CosimError with a message; never another exception, never a NaN let through."""
import json
import math

from hypothesis import HealthCheck, given, settings, strategies as st

from hydraulic_vsc import api, sweep
from hydraulic_vsc.master import CosimError, parse_value

JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=8),
                    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
                    max_leaves=12)
KEYS = st.sampled_from(["fmus", "connections", "signals", "parameters", "step", "stop_time", "start_time",
                        "coupling", "sweep", "names", "distributions", "base", "description", "bogus"])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(KEYS, JSON, max_size=6))
def test_a_scenario_file_loads_or_is_refused_in_one_line(tmp_path, data):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    try:
        sc = api.load_scenario(str(path))
        sweep.grid(sc)
    except CosimError as e:
        assert str(e) and "\n" not in str(e)


class Var:
    def __init__(self, type, min=None, max=None):
        self.name, self.type, self.min, self.max = "x", type, min, max


@settings(max_examples=500, deadline=None)
@given(st.text(max_size=12) | st.floats(allow_nan=True, allow_infinity=True) | st.integers() | st.booleans(),
       st.sampled_from([Var("Real", 0.0, 1e9), Var("Integer", 1, 3), Var("Boolean"), Var("Real")]))
def test_a_value_is_typed_and_in_range_or_refused(value, var):
    try:
        got = parse_value(value, var)
    except ValueError as e:
        assert str(e).startswith("x ")
        return
    if var.type == "Real":
        assert isinstance(got, float) and math.isfinite(got)
        assert (var.min is None or got >= var.min) and (var.max is None or got <= var.max)
    elif var.type == "Integer":
        assert isinstance(got, int) and 1 <= got <= 3
    else:
        assert isinstance(got, bool)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["type", "value", "time", "initial", "final", "start_time", "duration",
                                        "amplitude", "frequency", "offset", "phase", "file", "interpolation"]),
                       st.sampled_from(["constant", "step", "ramp", "sine", "table", "x"]) | JSON, max_size=6))
def test_a_signal_is_a_finite_function_or_refused(tmp_path, spec):
    from hydraulic_vsc.hvsc_spec.signals import make_signal
    try:
        f = make_signal(spec, "plant.u", tmp_path)
    except ValueError as e:
        assert str(e).startswith("signal plant.u")
        return
    assert all(math.isfinite(f(t)) for t in (0.0, 0.5, 1.0, 5.0, 1e6))
