"""A plant FMU compiled from C (HydraulicPlantC.c, the actuator with other names and units): the
yardstick of the benchmark and another tool's FMU in the tests. Built with gcc and the FMI headers that
fmpy ships."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

from ..master import CosimError

SOURCES = Path(__file__).parent


def build(name, out_dir, sources=SOURCES):
    """out_dir/NAME.fmu from NAME.c and NAME.xml (its modelDescription.xml) in the folder `sources`."""
    if shutil.which("gcc") is None:
        raise CosimError("gcc is needed to build the C plant FMU")
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise CosimError(f"cannot build {name}.fmu into {out_dir}: no such folder")
    source = Path(sources) / f"{name}.c"
    if not source.is_file():
        raise CosimError(f"cannot build {name}.fmu: no {source}")
    binary = out_dir / f"{name}.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    done = subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-parameter", f"-I{headers}",
                           f"-I{SOURCES}", str(source), "-o", str(binary), "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        errors = [line for line in done.stderr.splitlines() if "error" in line] or done.stderr.splitlines() or ["?"]
        raise CosimError(f"gcc could not compile {source}: {errors[0]}")
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(Path(sources) / f"{name}.xml", "modelDescription.xml")
        z.write(binary, f"binaries/linux64/{name}.so")
    return fmu
