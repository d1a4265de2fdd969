"""The plant's kernel compiled for the plant FMU: plant/model.py and plant/integrator.py, as they are, turned
into C extension modules by Cython (pure-Python mode: the .py files are the source, the .pxd files beside
them declare the C types where they pay) and gcc, the compiler the FMU shim already uses.

The extension modules go beside the .py files inside the FMU's package (hvsc_<digest>/plant/). Python's import system
takes an extension module before a .py of the same name, and only one whose file name carries its own ABI
tag (cpython-311-x86_64-linux-gnu): a host with another Python, or a build without Cython or gcc, runs the
.py files, the same physics, unchanged. `kernel()` in plant/model.py tells which one runs.
"""
import importlib
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path


MODULES = ("integrator", "model")   # of plant/, in the order they import each other


def available():
    """(True, what compiles) if Cython and gcc are here, else (False, why not)."""
    try:
        importlib.import_module("Cython")   # found is not enough: a broken install fails only when imported
    except Exception as e:
        return False, f"no Cython ({type(e).__name__}: pip install cython)"
    if shutil.which("gcc") is None:
        return False, "no gcc"
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file():
        return False, "no Python headers"
    return True, ""


def compile_plant(package):
    """Compile MODULES of the staged plant package folder `package` (hvsc_<digest>/plant) in place, leaving the
    extension modules beside the .py files; returns a one-line description of the kernel, e.g. "compiled
    (Cython 3.3.2, gcc, cpython-311-x86_64-linux-gnu)", or "Python (no gcc)" when it cannot compile."""
    ok, why = available()
    if not ok:
        return f"Python ({why})"
    import Cython
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    include = sysconfig.get_paths()["include"]
    for name in MODULES:
        source = Path(package) / f"{name}.py"
        c_file = source.with_suffix(".c")
        # cpow: err ** -0.2 of a C double stays a double (err >= 0), as Python's float power gives;
        # -fno-builtin-pow: x ** 2 stays libm's pow(x, 2.0), as Python's float power calls it (gcc would
        # make it x * x, which differs from glibc's pow in the last bit now and then); -ffp-contract=off:
        # no fused multiply-add where the CPU has one, which would round a*b+c once where Python rounds twice
        steps = ([sys.executable, "-m", "cython", "-3", "--fast-fail", "-X", "cpow=True", str(source), "-o",
                  str(c_file)],
                 ["gcc", "-shared", "-fPIC", "-O2", "-fno-strict-aliasing", "-fno-builtin-pow", "-ffp-contract=off",
                  f"-I{include}", str(c_file), "-o", str(source.with_name(name + suffix))])
        for cmd in steps:
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:   # the FMU carries the Python kernel, the same physics, and says why
                for made in Path(package).glob(f"*{suffix}"):
                    made.unlink()
                last = (done.stderr or done.stdout).strip().splitlines()
                return f"Python (cannot compile {name}.py: {last[-1] if last else cmd[0]})"
        c_file.unlink()
    return f"compiled (Cython {Cython.__version__}, gcc, {suffix.strip('.').rsplit('.', 1)[0]})"
