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
def fmu3_dir(tmp_path_factory):
    """The FMI 3.0 editions of the four FMUs (pythonfmu3), built once per test session; their folder."""
    pytest.importorskip("pythonfmu3")
    out = tmp_path_factory.mktemp("fmus3")
    build.ensure_built(out, build.FMUS3, force=True, fmi=3)
    return out / "fmi3"
