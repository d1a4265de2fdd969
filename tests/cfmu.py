"""Build an FMI 2.0 co-simulation FMU from C source with gcc and the FMI headers that fmpy ships."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

SOURCES = Path(__file__).parent / "fmus_c"


def build(name, out_dir):
    """out_dir/NAME.fmu from tests/fmus_c/NAME.c and NAME.xml (its modelDescription.xml)."""
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc is needed to build the C test FMUs")
    out_dir = Path(out_dir)
    binary = out_dir / f"{name}.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-parameter", f"-I{headers}",
                    str(SOURCES / f"{name}.c"), "-o", str(binary), "-lm"], check=True, capture_output=True)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(SOURCES / f"{name}.xml", "modelDescription.xml")
        z.write(binary, f"binaries/linux64/{name}.so")
    return fmu
