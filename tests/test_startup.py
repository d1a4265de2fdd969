"""A plain `run` process imports only what it needs: no plotting, report, sweep or SSP code, no scipy."""
from hydraulic_vsc import endurance


def test_a_run_process_loads_no_plotting_report_sweep_or_ssp_code(fmu_dir, tmp_path):
    seconds, top, loaded = endurance.run_imports(fmu_dir, tmp_path / "r.csv")
    assert loaded == []
    assert "numpy" in top and "fmpy" in top and seconds > 0   # the parse found the imports it needs
