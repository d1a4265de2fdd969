"""Build the project's FMUs with pythonfmu: the plant, the controller, and a signal source for systems
exported to other masters (SSP).

Each FMU bundles its wrapper script, the wrapper helpers (hvsc_fmi, hvsc_spec) and its model package
under a private name (plant -> hvsc_plant, controller -> hvsc_controller): FMUs share sys.modules
within a process, and a user's own pythonfmu FMU may well have a module called `controller`.
"""
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .master import CosimError

# model identifier -> the package it wraps (its name in the source tree, its name inside the FMU), if any
FMUS = {
    "HydraulicActuator": ("plant", "hvsc_plant"),
    "VSCForceController": ("controller", "hvsc_controller"),
    "SignalSource": (None, None),
}


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    return Path(next(iter(spec.submodule_search_locations)))


def sources(model):
    """The source files an FMU is built from (for the freshness check)."""
    fmu_src = _package_dir("hydraulic_vsc.fmu_src")
    package, _ = FMUS[model]
    files = [fmu_src / f"{model}.py", fmu_src / "hvsc_fmi.py"]
    for folder in ([_package_dir(package)] if package else []) + [_package_dir("hvsc_spec")]:
        files += sorted(folder.glob("*.py"))
    return files


def fmu_path(model, out_dir="build"):
    return Path(out_dir) / f"{model}.fmu"


def is_fresh(model, out_dir="build"):
    target = fmu_path(model, out_dir)
    return target.is_file() and target.stat().st_mtime >= max(f.stat().st_mtime for f in sources(model))


def build(model, out_dir="build"):
    """Build one FMU into out_dir; the file appears under its final name only when complete."""
    if model not in FMUS:
        raise CosimError(f"unknown FMU '{model}' (the project builds {', '.join(FMUS)})")
    package, private = FMUS[model]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    script, helper, *_ = sources(model)
    with tempfile.TemporaryDirectory(prefix="hvsc_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        shutil.copy2(script, stage)
        shutil.copy2(helper, stage)
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
        extra = [str(stage / "hvsc_fmi.py"), str(stage / "hvsc_spec")]
        shutil.copytree(_package_dir("hvsc_spec"), stage / "hvsc_spec", ignore=ignore)
        if package:
            shutil.copytree(_package_dir(package), stage / private, ignore=ignore)
            extra.append(str(stage / private))
        made = Path(tmp) / "out"
        cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / script.name), "-d", str(made), *extra]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        built = made / f"{model}.fmu"
        if done.returncode != 0 or not built.is_file():
            last = (done.stderr or done.stdout).strip().splitlines()
            raise CosimError(f"pythonfmu could not build {model}: {last[-1] if last else 'no output'}")
        partial = out_dir / f".{model}.fmu.partial"
        shutil.copyfile(built, partial)
        os.replace(partial, fmu_path(model, out_dir))
    return fmu_path(model, out_dir)


def ensure_built(out_dir="build", models=tuple(FMUS), force=False):
    """Build each FMU that is missing or older than its sources; return {model: (path, rebuilt)}."""
    return {m: (build(m, out_dir), True) if force or not is_fresh(m, out_dir) else (fmu_path(m, out_dir), False)
            for m in models}
