"""Scenarios: the system (FMUs, connections, signals, parameters) and the experiment, as JSON data.

An FMU entry is either the model identifier of one of the project's FMUs ("HydraulicActuator",
"VSCForceController"), built on demand, or a path to an .fmu file relative to the scenario's folder.
"""
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .master import COUPLINGS, CosimError

KEYS = {"description", "fmus", "connections", "signals", "parameters", "step", "start_time", "stop_time",
        "coupling", "sweep"}
BASELINE = "baseline"


@dataclass
class Scenario:
    fmus: dict
    connections: list
    signals: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    step: float = 0.003
    start_time: float = 0.0
    stop_time: float = 10.0
    coupling: str = "gauss-seidel"
    sweep: dict = field(default_factory=dict)   # "instance.name", "step" or "coupling" -> [values]: a grid
    description: str = ""
    folder: Path = Path(".")


def shipped():
    """Names of the scenarios shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files("hydraulic_vsc.scenarios").iterdir()
                  if p.name.endswith(".json"))


def load(name_or_path=None):
    """A scenario from a JSON file, or a shipped one by name (default: the paper's baseline step test)."""
    name_or_path = name_or_path or BASELINE
    path = Path(name_or_path)
    if not path.is_file():
        if str(name_or_path) in shipped():
            with resources.as_file(resources.files("hydraulic_vsc.scenarios") / f"{name_or_path}.json") as p:
                return _parse(p.read_text(), p.parent, str(name_or_path))
        raise CosimError(f"scenario not found: {name_or_path} (shipped: {', '.join(shipped())})")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise CosimError(f"cannot read scenario {path}: {e}") from None
    return _parse(text, path.resolve().parent, str(path))


def _parse(text, folder, label):
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise CosimError(f"scenario {label} is not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise CosimError(f"scenario {label} must be a JSON object")
    unknown = set(data) - KEYS
    if unknown:
        raise CosimError(f"scenario {label}: unknown key(s) {', '.join(sorted(unknown))}")
    for key, kind in (("fmus", dict), ("connections", list), ("signals", dict), ("parameters", dict),
                      ("sweep", dict)):
        if key in data and not isinstance(data[key], kind):
            raise CosimError(f"scenario {label}: '{key}' must be a JSON {'object' if kind is dict else 'array'}")
    if not data.get("fmus"):
        raise CosimError(f"scenario {label}: 'fmus' must name at least one FMU")
    if not all(isinstance(c, list) and len(c) == 2 and all(isinstance(x, str) for x in c)
               for c in data.get("connections", [])):
        raise CosimError(f"scenario {label}: each connection must be [\"a.output\", \"b.input\"]")
    for name, values in data.get("sweep", {}).items():
        if not isinstance(values, list) or not values:
            raise CosimError(f"scenario {label}: sweep.{name} must be a non-empty array of values")
    if data.get("coupling", "gauss-seidel") not in COUPLINGS:
        raise CosimError(f"scenario {label}: coupling must be one of {', '.join(COUPLINGS)}")
    return Scenario(folder=folder, **{k: v for k, v in data.items()})
