"""SSP 1.0 export: the archive runs in our master, in libcosim and in fmpy's SSP runner, with one answer."""
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from hydraulic_vsc import api
from hydraulic_vsc.master import CosimError

H, N, T_STEP = 0.003, 300, 0.3
NAMES = ["F", "x", "p_i", "p_o"]


def short():
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": T_STEP, "initial": 0.0, "final": 1000.0}}
    sc.parameters = {"controller.K_sigma": 3000.0}
    sc.stop_time = N * H
    return sc


@pytest.fixture(scope="module")
def archive(fmu_dir, tmp_path_factory):
    return api.export_ssp(short(), tmp_path_factory.mktemp("ssp") / "system.ssp", build_dir=fmu_dir)


def ours_after_each_step(coupling, fmu_dir):
    res = api.run(short(), coupling=coupling, build_dir=fmu_dir)
    return np.column_stack([res[f"plant.{n}"][1:N + 1] for n in NAMES])   # the others observe after a step


def close(mine, theirs):
    assert np.ptp(mine[:, 0]) > 20, "the reference step must move the force"
    return (np.abs(mine - theirs).max(axis=0) / np.ptp(mine, axis=0)).max()


def test_archive_layout(archive):
    with zipfile.ZipFile(archive) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert names == {"SystemStructure.ssd", "resources/VSCForceController.fmu", "resources/HydraulicActuator.fmu",
                     "resources/SignalSource.fmu"}
    for text in ('name="plant"', 'name="controller"', 'name="source_controller_F_d"', 'name="K_sigma"',
                 'startElement="plant" startConnector="F" endElement="controller" endConnector="F"'):
        assert text in ssd


def test_our_master_runs_the_archive_as_the_scenario(archive, fmu_dir):
    back = api.run(str(archive), build_dir=fmu_dir)
    direct = api.run(short(), build_dir=fmu_dir)
    for name in direct.columns:
        assert np.array_equal(back[name], direct[name]), name


def test_libcosim_runs_the_archive(archive, fmu_dir):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    ex = CosimExecution.from_ssp_file(ssp_path=str(archive), step_size=int(round(H * 1e9)))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(index["plant"])}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    rows = []
    for _ in range(N):
        ex.step(1)
        rows.append(observer.last_real_values(index["plant"], [refs[n] for n in NAMES]))
    assert close(ours_after_each_step("jacobi", fmu_dir), np.array(rows)) < 1e-9


def test_fmpy_runs_the_archive(archive, fmu_dir):
    """fmpy's runner applies parameters only from its parameter_set argument: we pass the archive's own."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, read_ssd
    bound = ParameterSet(name="archive")
    for component in read_ssd(str(archive)).system.elements:
        for binding in component.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    p.name = f"{component.name}.{p.name}"
                    bound.parameters.append(p)
    result = simulate_ssp(str(archive), stop_time=N * H - H / 2, step_size=H, parameter_set=bound)
    theirs = np.column_stack([result[f"plant.{n}"] for n in NAMES])
    assert len(theirs) == N
    assert close(ours_after_each_step("jacobi", fmu_dir), theirs) < 1e-9


def test_the_cli_exports_and_runs(tmp_path, fmu_dir):
    cli = [sys.executable, "-m", "hydraulic_vsc.cli"]
    done = subprocess.run([*cli, "export-ssp", "--build-dir", str(fmu_dir), "--set", "controller.K_sigma=3000",
                           "--out", "s.ssp"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    ran = subprocess.run([*cli, "run", "s.ssp", "--build-dir", str(fmu_dir), "--stop-time", "5.3", "--out", "r.csv"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert ran.returncode == 0, ran.stderr
    assert "source_controller_F_d.y" in (tmp_path / "r.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("member", ["../evil.fmu", "/abs/evil.fmu"])
def test_an_archive_that_climbs_out_is_refused(tmp_path, member):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("SystemStructure.ssd", "<x/>")
        z.writestr(member, "x")
    with pytest.raises(CosimError, match="points outside the archive"):
        api.load_scenario(str(bad))


def test_a_table_signal_cannot_be_exported(tmp_path, fmu_dir):
    sc = short()
    (tmp_path / "t.csv").write_text("time,value\n0,0\n1,1000\n")
    sc.signals = {"controller.F_d": {"type": "table", "file": "t.csv"}}
    with pytest.raises(CosimError, match="a 'table' signal cannot be exported"):
        api.export_ssp(sc, tmp_path / "x.ssp", build_dir=fmu_dir)
    assert not (tmp_path / "x.ssp").exists()


def test_validate_reports_each_fmu_and_the_system(archive, c_plant, tmp_path, fmu_dir):
    from hydraulic_vsc import validate
    text, problems = validate.render(validate.validate(archive))
    assert problems == 0, text
    assert "fits the plant slot" in text and "fits the controller slot" in text
    assert text.count("fmpy validate: ok") == 3 and "gauss-seidel order" in text
    # the C plant fits the plant slot only through a name map, and says which units need scaling
    names = {"u": "valve_cmd", "F": "force", "v": "velocity", "p_i": "pressure_in", "p_o": "pressure_out"}
    check = validate.interface_check(c_plant, "plant", names)
    assert not check.problems and "F is in kN, the loop uses N: scale its connection" in check.notes
    assert "does not fit the plant slot" in validate.interface_check(c_plant, "plant").problems[0]
    # a system whose connection has mismatched units is a problem, with the exit status 1
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "SystemStructure.ssd":
                data = data.replace(b'startConnector="F" endElement="controller" endConnector="F"',
                                    b'startConnector="x" endElement="controller" endConnector="F"')
            dst.writestr(item, data)
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "validate", str(broken)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 1 and "the units differ on 1 connection(s), plant.x [m] -> controller.F [N]" in done.stdout


@pytest.mark.parametrize("old, new", [
    (b'"coupling": "gauss-seidel"', b'"coupling": '),                              # the annotation is not JSON
    (b'stopTime="0.9"', b'stopTime="soon"'),
])
def test_a_damaged_archive_is_one_line_of_error(archive, tmp_path, fmu_dir, old, new):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            dst.writestr(item, data.replace(old, new) if item == "SystemStructure.ssd" else data)
    done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", "run", str(bad), "--build-dir", str(fmu_dir)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 2 and "is not a valid SSP archive" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("source", ["ABSOLUTE", "../HydraulicActuator.fmu", "resources/../../x.fmu",
                                    "file:///etc/passwd"])
def test_a_component_source_outside_the_archive_is_refused(archive, tmp_path, fmu_dir, source):
    """The .ssd may name an FMU anywhere; only the archive's own members are loaded (a real FMU at an
    absolute path included, so that an archive cannot make the master run code from elsewhere)."""
    source = str(fmu_dir / "HydraulicActuator.fmu") if source == "ABSOLUTE" else source
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "SystemStructure.ssd":
                data = data.replace(b'source="resources/HydraulicActuator.fmu"', f'source="{source}"'.encode())
                assert source.encode() in data
            dst.writestr(item, data)
    with pytest.raises(CosimError, match="outside the archive"):
        api.load_scenario(str(bad))
