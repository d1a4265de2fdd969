"""Build the project's FMUs with pythonfmu: the plant, the controller, the rig's sensors, and a signal source
exported to other masters (SSP).

Each FMU bundles its wrapper script, the wrapper helpers (hvsc_fmi, hvsc_guard, hvsc_plant_slot) and the
model packages (hydraulic_vsc.plant, .controller, .hvsc_spec) as one package under a private name,
`hvsc_model`: FMUs share sys.modules within a process, and a user's own pythonfmu FMU may well have a module
called `controller`. Every FMU carries the whole of hvsc_model, so whichever of them a process loads first
provides the package the others find (the model packages import each other relatively).
"""
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from . import compiled as kernels
from .master import CosimError

# the model identifiers of the FMI 2.0 FMUs, each built from fmu_src/<model>.py
FMUS = ("HydraulicActuator", "VSCForceController", "RigSensor", "SignalSource")
# FMI 3.0 builds (pythonfmu3, an optional dependency), from fmu_src/fmi3/, into OUT_DIR/fmi3/
FMUS3 = ("HydraulicActuator3",)
BUNDLED = "hvsc_model"                           # the model packages' name inside an FMU
MODEL_PACKAGES = ("plant", "controller", "hvsc_spec")  # subpackages of hydraulic_vsc, bundled in every FMU


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    return Path(next(iter(spec.submodule_search_locations)))


def sources(model, fmi=2):
    """The source files an FMU is built from (for the freshness check): script, helpers, packages."""
    fmu_src = _package_dir("hydraulic_vsc.fmu_src")
    files = [fmu_src / f"{model}.py" if fmi == 2 else fmu_src / "fmi3" / f"{model}.py", *_helpers(fmi)]
    for package in MODEL_PACKAGES:
        files += sorted(_package_dir(f"hydraulic_vsc.{package}").glob("*.py")) + \
            sorted(_package_dir(f"hydraulic_vsc.{package}").glob("*.pxd"))
    return files + ([fmu_src / "shim" / "hvsc_shim.c"] if fmi == 2 else [])


def _helpers(fmi):
    """The wrapper modules bundled beside the script."""
    fmu_src = _package_dir("hydraulic_vsc.fmu_src")
    shared = [fmu_src / "hvsc_guard.py", fmu_src / "hvsc_plant_slot.py"]
    return [fmu_src / "hvsc_fmi.py", *shared] if fmi == 2 else shared


def fmu_path(model, out_dir="build", fmi=2):
    return Path(out_dir) / (f"{model}.fmu" if fmi == 2 else f"fmi3/{model}.fmu")


def is_fresh(model, out_dir="build", fmi=2):
    target = fmu_path(model, out_dir, fmi)
    return target.is_file() and target.stat().st_mtime >= max(f.stat().st_mtime for f in sources(model, fmi))


def build(model, out_dir="build", fmi=2, compiled=True):
    """Build one FMU into out_dir (FMI 3.0: out_dir/fmi3); it appears under its final name only when complete.
    compiled: the FMI 2.0 plant carries the compiled kernel (hydraulic_vsc.compiled) when Cython and gcc are
    here; False, or elsewhere, the Python one. Its modelDescription's generationTool says which."""
    table = FMUS if fmi == 2 else FMUS3
    if model not in table:
        raise CosimError(f"unknown FMI {fmi} FMU '{model}' (the project builds {', '.join(table)})")
    if fmi == 3 and importlib.util.find_spec("pythonfmu3") is None:
        raise CosimError("FMI 3.0 FMUs need pythonfmu3: pip install pythonfmu3")
    target = fmu_path(model, out_dir, fmi)
    target.parent.mkdir(parents=True, exist_ok=True)
    script, helpers = sources(model, fmi)[0], _helpers(fmi)
    with tempfile.TemporaryDirectory(prefix="hvsc_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        slave = stage_script(script, stage, model, fmi)
        for helper in helpers:
            shutil.copy2(helper, stage)
        bundle = stage_model_packages(stage)
        kernel = None
        if model == "HydraulicActuator":
            kernel = kernels.compile_plant(bundle / "plant") if compiled else "Python (as asked)"
        extra = [str(stage / h.name) for h in helpers] + [str(p) for p in (slave, stage / BUNDLED) if p]
        made = Path(tmp) / "out"
        builder = "pythonfmu" if fmi == 2 else "pythonfmu3"
        cmd = [sys.executable, "-m", builder, "build", "-f", str(stage / script.name), "-d", str(made), *extra]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        built = made / f"{model}.fmu"
        if done.returncode != 0 or not built.is_file():
            last = (done.stderr or done.stdout).strip().splitlines()
            raise CosimError(f"{builder} could not build {model}: {last[-1] if last else 'no output'}")
        partial = target.with_name(f".{target.name}.partial")
        if fmi == 2 and shutil.which("gcc"):
            add_shim(built, partial, model, Path(tmp), kernel)
        else:
            shutil.copyfile(built, partial)
        os.replace(partial, target)
    return target


# pythonfmu 0.7's binary compiles and runs the FMU's script again at every instantiation (its findClass),
# and what that run makes it never frees (it leaks the list of the class's bases): a class defined in the
# script would be made anew and leaked with its code, 11 kB an instantiation. So the wrapper's class lives
# in a module of its own and the script only imports it. findClass also Py_DECREFs the script module's dict,
# a borrowed reference: the script takes one reference a run to match, or the dict would be freed under
# the module.
STUB = '''"""The FMU's script for pythonfmu: {model} lives in {module} (see hydraulic_vsc/build.py, STUB)."""
import ctypes

from {module} import {model}

ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
'''


def stage_script(script, stage, model, fmi):
    """Stage the wrapper `script`: as is for pythonfmu3, else as the module hvsc_slave_<model> beside a stub
    script <model>.py (STUB); returns the file to bundle beside the script, None if none."""
    if fmi != 2:
        shutil.copy2(script, stage)
        return None
    module = f"hvsc_slave_{model}"
    shutil.copy2(script, stage / f"{module}.py")
    (stage / script.name).write_text(STUB.format(model=model, module=module))
    return stage / f"{module}.py"


def stage_model_packages(stage):
    """stage/hvsc_model/: the model packages as one private package, ready for `pythonfmu build`."""
    bundle = Path(stage) / BUNDLED
    bundle.mkdir()
    (bundle / "__init__.py").write_text('"""hydraulic_vsc\'s model packages, bundled in an FMU."""\n')
    for package in MODEL_PACKAGES:
        shutil.copytree(_package_dir(f"hydraulic_vsc.{package}"), bundle / package,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return bundle


def python_config(wrapper):
    """resources/hvsc_python.cfg: the Python a host without one loads to run the FMU (this interpreter), and
    where pythonfmu's binary `wrapper` has finalizePythonInterpreter (see the shim), if nm can tell."""
    lib = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("INSTSONAME") or "")
    path = ":".join(p for p in sys.path if p and Path(p).is_dir())
    text = f"libpython={lib}\npythonpath={path}\npythonhome={sys.base_prefix}\n"
    if shutil.which("nm"):
        symbols = subprocess.run(["nm", str(wrapper)], capture_output=True, text=True).stdout.split("\n")
        found = [line.split()[0] for line in symbols if line.endswith(" T finalizePythonInterpreter")]
        if found:
            text += f"finalize_offset=0x{found[0]}\n"
    return text


def kernel_of(fmu):
    """The plant kernel an FMU says it carries (its generationTool's "plant kernel ..."), or "" if none."""
    with zipfile.ZipFile(fmu) as z:
        found = re.search(rb'generationTool="[^"]*; plant kernel ([^"]*)"', z.read("modelDescription.xml"))
    return found[1].decode() if found else ""


def add_shim(built, out, model, tmp, kernel=None):
    """Copy the FMU `built` to `out` with fmu_src/shim/hvsc_shim.c as its linux64 binary, in front of
    pythonfmu's (renamed <model>_pythonfmu.so), so that C and C++ hosts can load it (see the shim); `kernel`,
    the plant kernel's description, is appended to the model description's generationTool."""
    import fmpy
    source = _package_dir("hydraulic_vsc.fmu_src") / "shim" / "hvsc_shim.c"
    shim = tmp / "shim.so"
    done = subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                           str(source), "-o", str(shim), "-ldl"], capture_output=True, text=True)
    if done.returncode != 0:
        raise CosimError(f"cannot compile the FMU shim: {done.stderr.strip().splitlines()[-1]}")
    binary = f"binaries/linux64/{model}.so"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml" and kernel:
                data = re.sub(rb'generationTool="([^"]*)"', lambda m: b'generationTool="' + m[1] +
                              f"; plant kernel {kernel}".encode() + b'"', data, count=1)
            dst.writestr(f"binaries/linux64/{model}_pythonfmu.so" if item.filename == binary else item, data)
            if item.filename == binary:
                (tmp / "wrapper.so").write_bytes(data)
        dst.write(shim, binary)
        dst.writestr("resources/hvsc_python.cfg", python_config(tmp / "wrapper.so"))


def ensure_built(out_dir="build", models=tuple(FMUS), force=False, progress=None):
    """Build each FMU that is missing or older than its sources; return {model: (path, rebuilt)}.
    progress(done, total, model) is called before each of those to build (with the model it builds next) and
    at the end (with "")."""
    stale = [m for m in models if force or not is_fresh(m, out_dir)]
    built = {}
    for m in stale:
        if progress:
            progress(len(built), len(stale), m)
        built[m] = build(m, out_dir)
    if progress and stale:
        progress(len(stale), len(stale), "")
    return {m: (built[m], True) if m in built else (fmu_path(m, out_dir), False) for m in models}


def stale(out_dir="build", models=tuple(FMUS)):
    """The models of `models` that ensure_built would build: missing or older than their sources."""
    return [m for m in models if not is_fresh(m, out_dir)]
