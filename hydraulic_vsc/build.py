"""Build the project's FMUs: the plant, the controller, the rig's sensors, and a signal source exported to
other masters (SSP), each in FMI 2.0 (pythonfmu) and FMI 3.0 (pythonfmu3) from the same wrapper.

A wrapper in fmu_src/ declares its variables once (fmu_src/declared.py); the build composes it with an edition
(fmu_src/fmi2.py or fmi3.py) into the FMU's class. Every FMU carries its code as one package of its own,
hvsc_<digest>: the model packages (plant, controller, hvsc_spec) and fmu_src, laid out as in hydraulic_vsc,
named after a digest of those sources, the FMU and its FMI version. Its script imports that package from its
own resources folder (LOADER), so any number of FMUs, of any builds, share a process's one sys.modules
without one importing another's code, whatever the host does to sys.path or to the folders it unzipped: a
name is shared only by FMUs of the same sources.
"""
import hashlib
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

# the model identifiers of the FMI 2.0 FMUs, each the wrapper fmu_src/<model>.py
FMUS = ("HydraulicActuator", "VSCForceController", "RigSensor", "SignalSource")
# their FMI 3.0 editions (pythonfmu3, an optional dependency), into OUT_DIR/fmi3/: the same wrappers
FMUS3 = tuple(f"{model}3" for model in FMUS)
# subpackages of hydraulic_vsc that every FMU carries in its package, hvsc_<digest>
PACKAGES = ("plant", "controller", "hvsc_spec", "fmu_src")
PACKAGE = re.compile(r"hvsc_[0-9a-f]{12}")


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    return Path(next(iter(spec.submodule_search_locations)))


def wrapper_of(model, fmi=2):
    """The wrapper class (fmu_src/<wrapper>.py) of an FMU's model identifier."""
    table = FMUS if fmi == 2 else FMUS3
    if model not in table:
        raise CosimError(f"unknown FMI {fmi} FMU '{model}' (the project builds {', '.join(table)})")
    return FMUS[table.index(model)]


def _package_files(package):
    folder = _package_dir(f"hydraulic_vsc.{package}")
    return sorted(folder.glob("*.py")) + sorted(folder.glob("*.pxd"))


def sources(model, fmi=2):
    """The source files an FMU is built from (for the freshness check): the packages and the shim."""
    files = [f for package in PACKAGES for f in _package_files(package)]
    return files + sorted((_package_dir("hydraulic_vsc.fmu_src") / "shim").glob("*.c"))


def fmu_path(model, out_dir="build", fmi=2):
    return Path(out_dir) / (f"{model}.fmu" if fmi == 2 else f"fmi3/{model}.fmu")


def is_fresh(model, out_dir="build", fmi=2):
    target = fmu_path(model, out_dir, fmi)
    return target.is_file() and target.stat().st_mtime >= max(f.stat().st_mtime for f in sources(model, fmi))


def build(model, out_dir="build", fmi=2, compiled=True):
    """Build one FMU into out_dir (FMI 3.0: out_dir/fmi3); it appears under its final name only when complete.
    compiled: the plant carries the compiled kernel (hydraulic_vsc.compiled) when Cython and gcc are here;
    False, or elsewhere, the Python one. Its modelDescription's generationTool says which."""
    wrapper = wrapper_of(model, fmi)
    if fmi == 3 and importlib.util.find_spec("pythonfmu3") is None:
        raise CosimError("FMI 3.0 FMUs need pythonfmu3: pip install pythonfmu3")
    target = fmu_path(model, out_dir, fmi)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hvsc_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        plant = wrapper == "HydraulicActuator"
        wants = "compiled" if compiled and plant else "Python"
        package = stage_package(stage, lambda files: package_name(files, model, fmi, wants))
        kernel = (kernels.compile_plant(package / "plant") if compiled else "Python (as asked)") if plant else None
        script = stage_script(stage, package.name, model, wrapper, fmi)
        made = Path(tmp) / "out"
        builder = "pythonfmu" if fmi == 2 else "pythonfmu3"
        cmd = [sys.executable, "-m", builder, "build", "-f", str(script), "-d", str(made), str(package)]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        built = made / f"{model}.fmu"
        if done.returncode != 0 or not built.is_file():
            last = (done.stderr or done.stdout).strip().splitlines()
            raise CosimError(f"{builder} could not build {model}: {last[-1] if last else 'no output'}")
        partial = target.with_name(f".{target.name}.partial")
        if shutil.which("gcc"):
            add_shim(built, partial, model, Path(tmp), kernel, fmi)
        else:
            shutil.copyfile(built, partial)
        os.replace(partial, target)
    return target


def package_name(files, model, fmi, kernel):
    """hvsc_<digest>: 12 hex digits of the SHA-256 of the FMU's model identifier, FMI version, kernel and
    sources `files` ({path in the package: bytes})."""
    digest = hashlib.sha256(f"{model}\0FMI {fmi}\0{kernel}\0".encode())
    for path in sorted(files):
        digest.update(f"{path}\0{len(files[path])}\0".encode() + files[path])
    return f"hvsc_{digest.hexdigest()[:12]}"


def stage_package(stage, name):
    """stage/<name>/: the PACKAGES as one package, ready for `pythonfmu build`; `name` is a string, or a
    function of the package's files ({path: bytes}, see package_name) that gives it."""
    bundle = Path(stage) / ".package"
    bundle.mkdir()
    (bundle / "__init__.py").write_text('"""hydraulic_vsc\'s model packages and FMU wrappers, bundled in an '
                                        'FMU under a name of its own (see hydraulic_vsc/build.py)."""\n')
    for package in PACKAGES:
        (bundle / package).mkdir()
        for f in _package_files(package):
            shutil.copy2(f, bundle / package)
    files = {p.relative_to(bundle).as_posix(): p.read_bytes() for p in sorted(bundle.rglob("*")) if p.is_file()}
    final = Path(stage) / (name(files) if callable(name) else name)
    bundle.rename(final)
    return final


# The FMU's script: pythonfmu and pythonfmu3 import it by its name (resources/slavemodule.txt) with the FMU's
# resources folder just put first on sys.path; it imports the FMU's package from that folder itself, not
# through sys.path (pythonfmu 0.7 runs the script again at every instantiation, in the module of the first
# one: __file__ can name the folder of an earlier instantiation, since removed).
LOADER = '''import importlib.util
import os
import sys


def _own(name):
    """Import the package `name` from this FMU's resources folder, unless imported already (a name of the
    same sources)."""
    if name not in sys.modules:
        folder = next(os.path.join(p, name) for p in (sys.path[0], os.path.dirname(__file__))
                      if os.path.isfile(os.path.join(p, name, "__init__.py")))
        spec = importlib.util.spec_from_file_location(name, os.path.join(folder, "__init__.py"),
                                                      submodule_search_locations=[folder])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise


_own("{package}")
'''

# pythonfmu 0.7's binary compiles and runs the FMU's script again at every instantiation (its findClass),
# and what that run makes it never frees (it leaks the list of the class's bases): a class defined in the
# script would be made anew and leaked with its code, 11 kB an instantiation. So the FMI 2.0 class lives in
# a module of the package, <package>.fmu, and the script only imports it. findClass also Py_DECREFs the
# script module's dict, a borrowed reference: the script takes one reference a run to match, or the dict
# would be freed under the module.
SCRIPT2 = '''"""pythonfmu's script of {model}: its code is the package {package} beside it
(see hydraulic_vsc/build.py)."""
import ctypes
{loader}
from {package}.fmu import {model}  # noqa: E402

ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
'''
CLASS2 = '''"""{model}: the FMI 2.0 edition of fmu_src/{wrapper}.py (written by hydraulic_vsc/build.py)."""
from pythonfmu import Fmi2Slave

from .fmu_src.fmi2 import Edition
from .fmu_src.{wrapper} import {wrapper} as Wrapper


class {model}(Wrapper, Edition, Fmi2Slave):
    """{wrapper} as an FMI 2.0 co-simulation slave."""
'''
# pythonfmu3 imports the script once a process and finds the class by a line `class X(... Fmi3Slave ...):`
SCRIPT3 = '''"""pythonfmu3's script of {model}: its code is the package {package} beside it
(see hydraulic_vsc/build.py)."""
from pythonfmu3 import Fmi3Slave
{loader}
from {package}.fmu_src.fmi3 import Edition  # noqa: E402
from {package}.fmu_src.{wrapper} import {wrapper} as Wrapper  # noqa: E402


class {model}(Wrapper, Edition, Fmi3Slave):
    """{wrapper} as an FMI 3.0 co-simulation slave."""
'''


def stage_script(stage, package, model, wrapper, fmi):
    """The FMU's script, stage/<model>_<digest>.py (a module name of that build only), and for FMI 2.0 the
    module of its class in the package; returns the script's path."""
    fields = dict(model=model, wrapper=wrapper, package=package, loader=LOADER.replace("{package}", package))
    if fmi == 2:
        (Path(stage) / package / "fmu.py").write_text(CLASS2.format(**fields))
    script = Path(stage) / f"{model}_{package.removeprefix('hvsc_')}.py"
    script.write_text((SCRIPT2 if fmi == 2 else SCRIPT3).format(**fields))
    return script


def package_of(fmu):
    """The name of the package an FMU built here carries (hvsc_<digest>), None if none."""
    with zipfile.ZipFile(fmu) as z:
        return _package(z)


def _package(z):
    """package_of of the open archive z."""
    found = {m[0] for n in z.namelist() for m in [PACKAGE.match(n.removeprefix("resources/"))] if m}
    return found.pop() if len(found) == 1 else None


def is_project_fmu(fmu):
    """Whether the file `fmu` is one of the project's FMUs (FMUS, FMUS3) as built here, wherever it lies: it
    carries the project's package and one of their model names."""
    try:
        with zipfile.ZipFile(fmu) as z:
            name = re.search(rb'modelName="([^"]*)"', z.read("modelDescription.xml"))
            package = _package(z)
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    return bool(name) and name[1].decode() in FMUS + FMUS3 and package is not None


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


# where each FMI version keeps the Linux x86-64 binary
BINARY = {2: "binaries/linux64/{model}.so", 3: "binaries/x86_64-linux/{model}.so"}


def add_shim(built, out, model, tmp, kernel=None, fmi=2):
    """Copy the FMU `built` to `out` with fmu_src/shim/hvsc_shim.c (for its FMI version) as its Linux binary,
    in front of pythonfmu's (renamed <model>_pythonfmu.so), so that C and C++ hosts can load it (see the shim);
    `kernel`, the plant kernel's description, is appended to the model description's generationTool."""
    import fmpy
    source = _package_dir("hydraulic_vsc.fmu_src") / "shim" / "hvsc_shim.c"
    shim = tmp / "shim.so"
    done = subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-DHVSC_FMI={fmi}",
                           f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(source), "-o", str(shim), "-ldl"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise CosimError(f"cannot compile the FMU shim: {done.stderr.strip().splitlines()[-1]}")
    binary = BINARY[fmi].format(model=model)
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml" and kernel:
                data = re.sub(rb'generationTool="([^"]*)"', lambda m: b'generationTool="' + m[1] +
                              f"; plant kernel {kernel}".encode() + b'"', data, count=1)
            dst.writestr(binary.replace(".so", "_pythonfmu.so") if item.filename == binary else item, data)
            if item.filename == binary:
                (tmp / "wrapper.so").write_bytes(data)
        dst.write(shim, binary)
        dst.writestr("resources/hvsc_python.cfg", python_config(tmp / "wrapper.so"))


def ensure_built(out_dir="build", models=tuple(FMUS), force=False, progress=None, fmi=2):
    """Build each FMU (of FMI version `fmi`) that is missing or older than its sources; return {model: (path,
    rebuilt)}. progress(done, total, model) is called before each of those to build (with the model it builds
    next) and at the end (with "")."""
    stale = [m for m in models if force or not is_fresh(m, out_dir, fmi)]
    built = {}
    for m in stale:
        if progress:
            progress(len(built), len(stale), m)
        built[m] = build(m, out_dir, fmi)
    if progress and stale:
        progress(len(stale), len(stale), "")
    return {m: (built[m], True) if m in built else (fmu_path(m, out_dir, fmi), False) for m in models}


def stale(out_dir="build", models=tuple(FMUS), fmi=2):
    """The models of `models` that ensure_built would build: missing or older than their sources."""
    return [m for m in models if not is_fresh(m, out_dir, fmi)]
