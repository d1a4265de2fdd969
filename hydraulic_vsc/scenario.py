"""Scenarios: the system (FMUs, connections, signals, parameters) and the experiment, as JSON data.

A scenario may name a "base" scenario (a file, relative to its own folder, or a shipped name): its keys
replace the base's, except "parameters", which are merged over the base's. Relative paths in the merged
scenario resolve against the folder of the scenario that was loaded.

An FMU entry is either the model identifier of one of the project's FMUs ("HydraulicActuator",
"VSCForceController"), built on demand, or a path to an .fmu file relative to the scenario's folder.
"""
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .master import COUPLINGS, CosimError, did_you_mean
from .master.unzip import digest

KEYS = {"description", "fmus", "connections", "signals", "parameters", "step", "start_time", "stop_time",
        "coupling", "sweep", "names", "distributions", "events", "feedthrough", "tolerance", "loop_tolerance",
        "loop_passes", "inputs"}
BASELINE = "baseline"


@dataclass
class Scenario:
    fmus: dict
    connections: list = field(default_factory=list)
    signals: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    step: float = 0.003
    start_time: float = 0.0
    stop_time: float = 10.0
    coupling: str = "gauss-seidel"
    sweep: dict = field(default_factory=dict)   # a grid {axis: [values]} or a list of points [{axis: value}]
    names: dict = field(default_factory=dict)   # {instance: {system name: the FMU's own name}}
    distributions: dict = field(default_factory=dict)   # {"instance.name": {"type": "normal"|"uniform", ...}}
    events: list = field(default_factory=list)   # [{"time": s, "set": {"instance.name": value}}]: faults
    feedthrough: dict = field(default_factory=dict)   # {instance: false | "none" | true | "all"}, see CoSimulation
    tolerance: float = None   # the FMUs' setupExperiment tolerance (None: each one's DefaultExperiment's)
    loop_tolerance: float = 1e-10   # algebraic loops: the relative error estimate at which the iteration stops
    loop_passes: int = 100          # and the passes after which it fails
    inputs: dict = field(default_factory=dict)   # {instance: CSV table of its inputs and tunable parameters}
    description: str = ""
    folder: Path = Path(".")


def table_digests(sc):
    """{name, as the scenario gives it: content digest, or None if it is not a file} of the tables the scenario's
    signals and inputs name."""
    names = [spec["file"] for spec in sc.signals.values() if isinstance(spec, dict) and spec.get("file")]
    paths = {str(name): Path(sc.folder) / name for name in names + list(sc.inputs.values())}
    return {name: digest(path) if path.is_file() else None for name, path in paths.items()}


def shipped():
    """Names of the scenarios shipped with the package, those in subfolders as FOLDER/NAME (faults/supply-drop)."""
    root = resources.files("hydraulic_vsc.scenarios")
    names = []
    for entry in root.iterdir():
        for p in entry.iterdir() if entry.is_dir() else [entry]:
            if p.name.endswith(".json"):
                names.append(p.name[:-5] if p is entry else f"{entry.name}/{p.name[:-5]}")
    return sorted(names)


def load(name_or_path=None):
    """A scenario from a JSON file or an SSP archive (.ssp), or a shipped one by name (default: the paper's
    baseline step test); a Scenario is returned as it is."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    if str(name_or_path or "").lower().endswith(".ssp"):
        from . import ssp   # ssp builds Scenarios: imported here to keep the modules' order one-way
        return ssp.load(name_or_path)
    return _parse(*_read(name_or_path or BASELINE, Path(".")))


def _read(name_or_path, folder, seen=()):
    """(data with its "base" chain merged in, folder, label) of a scenario file or shipped name."""
    path = Path(name_or_path) if Path(name_or_path).is_absolute() else folder / name_or_path
    label = str(name_or_path) if str(name_or_path).isprintable() else repr(str(name_or_path))
    if path.is_file():
        try:
            text, folder = path.read_text(), path.resolve().parent
        except (OSError, UnicodeDecodeError) as e:
            raise CosimError(f"cannot read scenario {path}: {e}") from None
    elif label in shipped():
        text = (resources.files("hydraulic_vsc.scenarios") / f"{label}.json").read_text()
        with resources.as_file(resources.files("hydraulic_vsc.scenarios")) as folder:
            pass
    else:
        raise CosimError(f"scenario not found: {label}{did_you_mean(label, shipped())} "
                         f"(shipped: {', '.join(shipped())})")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise CosimError(f"scenario {label} is not valid JSON: {e}") from None
    if isinstance(data, dict) and "base" in data:
        base = data.pop("base")
        if not isinstance(base, str) or base in seen or len(seen) > 20:
            raise CosimError(f"scenario {label}: 'base' must name another scenario, without a cycle (got {base!r})")
        merged, _, _ = _read(base, folder, (*seen, label))
        if not all(isinstance(d.get("parameters", {}), dict) for d in (merged, data)):
            raise CosimError(f"scenario {label}: 'parameters' must be a JSON object")
        parameters = {**merged.get("parameters", {}), **data.pop("parameters", {})}
        data = {**merged, **data, "parameters": parameters}
    return data, folder, label


def _parse(data, folder, label):
    if not isinstance(data, dict):
        raise CosimError(f"scenario {label} must be a JSON object")
    unknown = set(data) - KEYS
    if unknown:
        raise CosimError(f"scenario {label}: unknown key(s) {', '.join(sorted(unknown))}"
                         f"{did_you_mean(min(unknown), KEYS)}")
    for key, kind in (("fmus", dict), ("connections", list), ("signals", dict), ("parameters", dict),
                      ("names", dict), ("distributions", dict), ("events", list), ("feedthrough", dict),
                      ("inputs", dict)):
        if key in data and not isinstance(data[key], kind):
            raise CosimError(f"scenario {label}: '{key}' must be a JSON {'object' if kind is dict else 'array'}")
    if not data.get("fmus"):
        raise CosimError(f"scenario {label}: 'fmus' must name at least one FMU")
    if not all((isinstance(c, list) and len(c) == 2 and all(isinstance(x, str) for x in c)) or isinstance(c, dict)
               for c in data.get("connections", [])):
        raise CosimError(f"scenario {label}: each connection must be [\"a.output\", \"b.input\"] or "
                         f"{{\"from\": ..., \"to\": ..., \"factor\": ..., \"offset\": ...}}")
    if not all(isinstance(m, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in m.items())
               for m in data.get("names", {}).values()):
        raise CosimError(f"scenario {label}: 'names' maps an instance to {{\"system name\": \"FMU name\"}}")
    sweep = data.get("sweep", {})
    if isinstance(sweep, dict):
        if not all(isinstance(values, list) and values for values in sweep.values()):
            raise CosimError(f"scenario {label}: each sweep axis must be a non-empty array of values")
    elif not (isinstance(sweep, list) and sweep and all(isinstance(p, dict) for p in sweep)):
        raise CosimError(f"scenario {label}: 'sweep' must be an object of axes or a non-empty array of points")
    if data.get("coupling", "gauss-seidel") not in COUPLINGS:
        raise CosimError(f"scenario {label}: coupling must be one of {', '.join(COUPLINGS)}")
    return Scenario(folder=folder, **{k: v for k, v in data.items()})
