import importlib.util
from pathlib import Path

import pytest

from hydraulic_vsc import build


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's two FMUs, built once per test session with the real pythonfmu builder."""
    out = tmp_path_factory.mktemp("fmus")
    build.ensure_built(out, force=True)
    return out


@pytest.fixture(scope="session")
def c_plant(tmp_path_factory):
    """HydraulicPlantC.fmu, compiled from C: the actuator with other names and units."""
    from hydraulic_vsc import yardstick
    return yardstick.build("HydraulicPlantC", tmp_path_factory.mktemp("cfmu"))


@pytest.fixture(scope="session")
def faulty(tmp_path_factory):
    """Faulty.fmu (tests/fmus_c/Faulty.c): a C FMU that fails on purpose, in the way its `mode` says."""
    from hydraulic_vsc import yardstick
    return yardstick.build("Faulty", tmp_path_factory.mktemp("faulty"), Path(__file__).parent / "fmus_c")


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory):
    """The FMI 3.0 editions of the four FMUs (pythonfmu3), built once per test session; their folder."""
    pytest.importorskip("pythonfmu3")
    out = tmp_path_factory.mktemp("fmus3")
    build.ensure_built(out, build.FMUS3, force=True, fmi=3)
    return out / "fmi3"


@pytest.fixture(scope="session")
def editions(fmu_dir, request):
    """{model: FMU path} of every FMU the project builds: the four FMI 2.0 ones, and their FMI 3.0 editions
    where pythonfmu3 is installed."""
    paths = {model: fmu_dir / f"{model}.fmu" for model in build.FMUS}
    if importlib.util.find_spec("pythonfmu3") is not None:
        fmu3_dir = request.getfixturevalue("fmu3_dir")
        paths.update({m: fmu3_dir / f"{m}.fmu" for m in build.FMUS3})
    return paths
