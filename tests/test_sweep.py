"""Sweeps: the grid, worker processes against in-process runs, failed runs, the table, the CLI."""
import json
import subprocess
import sys

import numpy as np
import pytest

from hydraulic_vsc import api, store, sweep
from hydraulic_vsc.analysis import metrics
from hydraulic_vsc.master import CosimError


def short(stop_time=1.6):
    """Static valve, step at 0.1 s, 1.6 s long by default: about 0.3 s of wall time a run."""
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}}
    sc.parameters = {"plant.valve_dynamics": False}
    sc.stop_time = stop_time
    return sc


def test_grid_is_the_product_of_the_axes_and_vary_replaces_an_axis():
    sc = short()
    sc.sweep = {"controller.K_sigma": [1, 2], "coupling": ["jacobi"]}
    points = sweep.grid(sc, {"coupling": ["gauss-seidel", "jacobi"], "step": [0.001]})
    assert points == [{"controller.K_sigma": k, "coupling": c, "step": 0.001}
                      for k in (1, 2) for c in ("gauss-seidel", "jacobi")]
    with pytest.raises(CosimError, match="must be INSTANCE.NAME or one of step"):
        sweep.grid(sc, {"K_sigma": [1]})
    sc.sweep = [{"controller.alpha": 0.25, "controller.K_sigma": 474.2},
                {"controller.alpha": 0.5, "controller.K_sigma": 63.2}]
    assert sweep.grid(sc, {"coupling": ["jacobi"]}) == [{**p, "coupling": "jacobi"} for p in sc.sweep]
    assert sweep.grid(sc, {"controller.alpha": [0.1]}) == [{"controller.K_sigma": k, "controller.alpha": 0.1}
                                                           for k in (474.2, 63.2)]
    sc.sweep = [{"controller.alpha": 0.25}, {"controller.K_sigma": 474.2}]
    with pytest.raises(CosimError, match="must all set the same names"):
        sweep.grid(sc)


@pytest.mark.parametrize("vary, message", [
    ({"controller.K_sigma": ["1000", "fast"]}, "K_sigma is Real"),
    ({"controller.bogus": [1]}, "has no variable 'bogus'"),
    ({"step": ["0.001", "x"]}, "step must be a number"),
    ({"coupling": ["magic"]}, "coupling must be one of"),
])
def test_bad_values_fail_before_any_run(tmp_path, fmu_dir, vary, message):
    with pytest.raises(CosimError, match=message):
        sweep.run(short(), vary=vary, out_dir=tmp_path, build_dir=fmu_dir, workers=1)
    assert not (tmp_path / sweep.RUNS).exists() or not any((tmp_path / sweep.RUNS).iterdir())


def test_workers_give_the_runs_of_a_plain_api_call(tmp_path, fmu_dir):
    """Each worker's CSV equals an in-process api.run of its setting, and the table holds its metrics."""
    vary = {"controller.K_sigma": [1500.0, 3000.0], "coupling": ["gauss-seidel", "jacobi"]}
    seen = []
    rows, table = sweep.run(short(), vary=vary, out_dir=tmp_path, build_dir=fmu_dir, workers=2,
                            keep=store.Keep("all", "csv"), progress=lambda done, total, row: seen.append((done, total)))
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert [r["run"] for r in rows] == [0, 1, 2, 3] and all(r["status"] == "ok" for r in rows)
    back = sweep.read_table(table)
    assert sweep.axes_of(back) == ["controller.K_sigma", "coupling"]
    for row, saved in zip(rows, back):
        res = api.run(short(), set={"controller.K_sigma": row["controller.K_sigma"]}, coupling=row["coupling"],
                      build_dir=fmu_dir)
        mine = api.read_csv(tmp_path / row["file"])
        assert np.array_equal(mine["plant.F"], res["plant.F"])   # CSV keeps repr precision
        expected = metrics.of_results(res)
        for name in metrics.NAMES:
            assert saved[name] == pytest.approx(expected[name], rel=1e-12) if expected[name] is not None \
                else saved[name] is None
    # the gain is felt: twice the gain, about half the reaching time at gauss-seidel (eq 16: 0.67 and 0.33 s)
    assert rows[2]["reaching_time_s"] < 0.7 * rows[0]["reaching_time_s"]


def test_a_failed_run_is_recorded_and_the_others_go_on(tmp_path, fmu_dir):
    """A return pressure above the supply is refused by the controller at initialisation (a relation between
    two parameters, which no declared bound the master could check first says)."""
    rows, table = sweep.run(short(), vary={"controller.p_e": [3e7, 0.0]}, set={"controller.reaching_law": 3,
                            "controller.alpha": 0.5}, out_dir=tmp_path, build_dir=fmu_dir, workers=2)
    assert [r["status"] for r in rows] == ["failed", "ok"]
    assert "p_e must be below p_s" in rows[0]["error"] and rows[0]["file"] == ""
    assert rows[1]["reaching_time_s"] is not None
    assert [r["status"] for r in sweep.read_table(table)] == ["failed", "ok"]


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def scenario_file(tmp_path):
    sc = json.loads((api.load_scenario().folder / "baseline.json").read_text())
    sc.update(signals={"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}},
              parameters={"plant.valve_dynamics": False}, stop_time=1.6, sweep={"controller.K_sigma": [1500, 3000]})
    path = tmp_path / "short.json"
    path.write_text(json.dumps(sc))
    return path


def test_cli_sweep_table_plot_and_exit_status(tmp_path, fmu_dir):
    path = scenario_file(tmp_path)
    done = cli("sweep", str(path), "--build-dir", str(fmu_dir), "--out-dir", "s", "--plot", "s.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 runs: 2 ok" in done.stdout and "2/2" not in done.stderr   # no progress bar in a pipe
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = sweep.read_table(tmp_path / "s" / "table.csv")
    assert [r["controller.K_sigma"] for r in rows] == [1500, 3000]
    failed = cli("sweep", str(path), "--build-dir", str(fmu_dir), "--out-dir", "f", "--vary",
                 "controller.p_e=3e7,0", cwd=tmp_path)
    assert failed.returncode == 1 and "p_e must be below p_s" in failed.stderr
    assert "Traceback" not in failed.stderr
    bad = cli("sweep", str(path), "--build-dir", str(fmu_dir), "--vary", "controller.K_sigma=", cwd=tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_cli_run_metrics_and_plot(tmp_path, fmu_dir):
    path = scenario_file(tmp_path)
    done = cli("run", str(path), "--build-dir", str(fmu_dir), "--out", "r.csv", "--metrics", "m.json",
               "--plot", "c.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = json.loads((tmp_path / "m.json").read_text())
    assert written == pytest.approx(metrics.of_results(api.read_csv(tmp_path / "r.csv")))
    assert "reaching_time_s" in done.stdout
    assert (tmp_path / "c.png").stat().st_size > 10_000
    plotted = cli("plot", "r.csv", "--components", "--out", "p.png", cwd=tmp_path)
    assert plotted.returncode == 0 and (tmp_path / "p.png").is_file()
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    bad = cli("plot", "junk.csv", cwd=tmp_path)
    assert bad.returncode == 2 and "not a result file" in bad.stderr and "Traceback" not in bad.stderr


def test_every_shipped_scenario_loads_and_its_grid_fits_the_fmus(fmu_dir):
    """Each shipped scenario parses (with its base), and each sweep point names real parameters with
    values in range: the check sweep.run makes before any run, here without running."""
    from hydraulic_vsc.master import CoSimulation
    from hydraulic_vsc.scenario import shipped
    names = shipped()
    assert {"baseline", "fig2-printed", "fig7-rate", "ideal-power", "design-jacobi", "remedy-rig",
            "faults/nominal", "faults/valve-sticking"} <= set(names)
    for name in names:
        sc = api.load_scenario(name)
        sensed = {"sensor": "RigSensor"} if name.startswith("faults/") or name.endswith("-noise") else {}
        assert sc.description and sc.fmus == {"controller": "VSCForceController", "plant": "HydraulicActuator",
                                              **sensed}
        fmus = api.resolve_fmus(sc, build_dir=fmu_dir)
        for point in sweep.grid(sc):
            settings, options = sweep.split_point(point)
            CoSimulation(fmus, sc.connections, sc.signals, {**sc.parameters, **settings}, events=sc.events)


def test_base_merges_parameters_and_refuses_cycles(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"base": "baseline", "parameters": {"plant.beta": 7e8},
                                                 "stop_time": 2.0}))
    (tmp_path / "b.json").write_text(json.dumps({"base": "a.json", "parameters": {"controller.K_sigma": 10.0}}))
    sc = api.load_scenario(str(tmp_path / "b.json"))
    assert sc.parameters == {"plant.beta": 7e8, "controller.K_sigma": 10.0} and sc.stop_time == 2.0
    assert sc.connections == api.load_scenario().connections
    (tmp_path / "c.json").write_text(json.dumps({"base": "d.json"}))
    (tmp_path / "d.json").write_text(json.dumps({"base": "c.json"}))
    with pytest.raises(CosimError, match="without a cycle"):
        api.load_scenario(str(tmp_path / "c.json"))
    (tmp_path / "e.json").write_text(json.dumps({"base": "missing.json"}))
    with pytest.raises(CosimError, match="scenario not found: missing.json"):
        api.load_scenario(str(tmp_path / "e.json"))


def test_sample_draws_from_the_distributions_with_a_seed():
    sc = api.load_scenario("robustness")
    a, b, c = sweep.grid(sc, sample=200, seed=1), sweep.grid(sc, sample=200, seed=1), sweep.grid(sc, sample=200, seed=2)
    assert a == b and a != c and len(a) == 200
    beta = np.array([p["plant.beta"] for p in a])
    k_e = np.array([p["plant.k_e"] for p in a])
    assert abs(beta.mean() - 689e6) < 4 * 34.45e6 / np.sqrt(200)       # 4 standard errors
    assert 60e3 <= k_e.min() and k_e.max() <= 90e3
    grid = sweep.grid(sc, {"controller.K_sigma": [1000.0, 2000.0]}, sample=3, seed=1)
    assert len(grid) == 6 and grid[0]["controller.K_sigma"] == 1000.0 and grid[3]["plant.beta"] == grid[0]["plant.beta"]
    sc.distributions = {"plant.beta": {"type": "normal", "mean": 689e6, "std": -1}}
    with pytest.raises(CosimError, match="std >= 0"):
        sweep.grid(sc, sample=2)
    sc.distributions = {}
    with pytest.raises(CosimError, match="--sample needs the scenario's 'distributions'"):
        sweep.grid(sc, sample=2)


def test_the_grid_makes_each_point_as_it_is_asked_for():
    """The grid is the product its points are: the same points, in the same order, with their names in the same
    order, as the comprehension over the scenario's points, the axes given and the draws (numpy's generator,
    drawn here column by column); by index, negative index and slice."""
    sc = api.load_scenario("robustness-rig")
    vary = {"controller.phi": [0.0, 50.0], "step": [0.003, 0.001]}
    points = sweep.grid(sc, vary, sample=5, seed=3)
    rng = np.random.default_rng(3)
    drawn = {name: (rng.uniform(spec["low"], spec["high"], 5)) for name, spec in sc.distributions.items()}
    expected = [{**{k: v for k, v in p.items() if k not in vary}, "controller.phi": phi, "step": step,
                 **{name: float(column[i]) for name, column in drawn.items()}}
                for p in sc.sweep for phi in vary["controller.phi"] for step in vary["step"] for i in range(5)]
    assert len(points) == len(expected) == 40
    assert [list(p.items()) for p in points] == [list(p.items()) for p in expected]   # names in order too
    assert points[-1] == expected[-1] and points[7:12] == expected[7:12] and points == expected
    with pytest.raises(IndexError):
        points[40]
    # a distribution of a name an axis gives: the axis's place, the draw's value
    sc.sweep = {"plant.k_e": [1.0, 2.0], "controller.K_sigma": [100.0]}
    mixed = sweep.grid(sc, sample=2, seed=3)
    assert [list(p) for p in mixed] == [["plant.k_e", "controller.K_sigma", "plant.beta", "plant.tau"]] * 4
    assert [p["plant.k_e"] for p in mixed] == [float(v) for v in drawn["plant.k_e"][:2]] * 2
    assert sweep.grid(sc, sample=10 ** 6).drawn.columns["plant.beta"].nbytes == 8 * 10 ** 6   # columns, not dicts


def test_the_grid_holds_its_own_values_and_a_draw_may_give_a_name_a_point_lacks():
    sc = api.load_scenario("robustness-rig")
    gains = [100.0, 200.0]
    points = sweep.grid(sc, {"controller.K_sigma": gains, "controller.phi": (v for v in (1.0, 2.0))})
    gains[0] = -1.0   # changed after the grid (and its check) is made: no run sees it
    assert [(p["controller.K_sigma"], p["controller.phi"]) for p in points][:4] == \
        [(100.0, 1.0), (100.0, 2.0), (200.0, 1.0), (200.0, 2.0)]
    sc.sweep = [{"plant.tau": 0.01}, {}]   # every point sets plant.tau once the draws are in
    drawn = sweep.grid(sc, sample=2)
    assert [list(p) for p in drawn] == [["plant.tau", "plant.k_e", "plant.beta"]] * 2 + \
        [["plant.k_e", "plant.beta", "plant.tau"]] * 2


def test_the_draws_are_checked_whatever_the_parameter_takes(tmp_path, fmu_dir):
    """A uniform distribution whose ends an Integer parameter takes still gives draws it does not: refused
    before any run, naming the first draw."""
    sc = api.load_scenario("robustness-rig")
    sc.distributions = {"controller.structure": {"type": "uniform", "low": 1, "high": 3}}
    with pytest.raises(CosimError, match=r"distribution of controller.structure: draw 1 of 4 is out of range: "
                                         r"controller.structure is Integer"):
        sweep.run(sc, sample=4, out_dir=tmp_path / "s", build_dir=fmu_dir, workers=1)
    assert not (tmp_path / "s" / sweep.RUNS).exists()


def test_runs_do_not_depend_on_their_order(tmp_path, fmu_dir):
    """In one process the FMUs are unzipped once and instantiated afresh for every run: the same settings
    give the same numbers whichever runs came before."""
    forward, _ = sweep.run(short(), vary={"controller.K_sigma": [1500.0, 3000.0]}, out_dir=tmp_path / "f",
                           build_dir=fmu_dir, workers=1, keep=store.Keep(["plant.F"]))
    backward, _ = sweep.run(short(), vary={"controller.K_sigma": [3000.0, 1500.0]}, out_dir=tmp_path / "b",
                            build_dir=fmu_dir, workers=1, keep=store.Keep(["plant.F"]))
    for a, b in zip(forward, reversed(backward)):
        assert np.array_equal(store.read_results(tmp_path / "f" / a["file"])["plant.F"],
                              store.read_results(tmp_path / "b" / b["file"])["plant.F"])


def test_run_options_are_checked_before_any_run(tmp_path, fmu_dir):
    with pytest.raises(CosimError, match="step must be > 0"):
        sweep.run(short(), vary={"step": [0.003, 0.0]}, out_dir=tmp_path, build_dir=fmu_dir, workers=1)
    assert not (tmp_path / sweep.RUNS).exists()


def test_short_runs_go_to_the_workers_in_batches_and_give_one_process_rows(tmp_path, fmu_dir, monkeypatch):
    from hydraulic_vsc.sweep import execution
    pools = []

    class Seen(execution.Pool):
        def __init__(self, workers):
            super().__init__(workers)
            pools.append(self)
    monkeypatch.setattr(execution, "Pool", Seen)
    vary = {"controller.K_sigma": [1000.0 + 25 * k for k in range(80)]}   # 0.3 s runs: a few ms each
    one, _ = sweep.run(short(0.3), vary=vary, out_dir=tmp_path / "one", build_dir=fmu_dir, workers=1)
    two, _ = sweep.run(short(0.3), vary=vary, out_dir=tmp_path / "two", build_dir=fmu_dir, workers=2)
    assert pools[0].batch > 1   # the runs went several to a task
    assert two == one and {r["status"] for r in one} == {"ok"}


def test_a_worker_told_to_stop_runs_no_more_of_its_batch(fmu_dir):
    import signal
    import threading
    from hydraulic_vsc.master.results import _STOP
    from hydraulic_vsc.sweep import batches, execution
    sc = short(600.0)   # about 3 s a run: the first is still going when the worker is told
    fmus = api.resolve_fmus(sc, None, fmu_dir)
    tasks = [(i, sc, dict(sc.parameters), {"controller.K_sigma": 1500.0 + i}, fmus, 1.0,
              dict(isolate=False, timeout=None), frozenset(), store.Keep()) for i in range(3)]
    told = threading.Timer(0.8, execution._told_to_stop, (signal.SIGTERM, None))
    told.start()
    try:
        done = batches.run_batch(tasks, budget=1e9)
    finally:
        told.cancel()
        batches._TOLD.clear()
        _STOP.clear()
    # the run going is stopped, and it consumes the stop request: the rest of the batch is left by _TOLD
    assert [row["status"] for (row, _), _ in done] == [sweep.NOT_RUN] * 3


def test_a_sweep_of_runs_not_ok_holds_a_few_rows_and_the_command_line_counts_the_rest(tmp_path, fmu_dir,
                                                                                    monkeypatch, capsys):
    from hydraulic_vsc import cli
    monkeypatch.setattr(sweep, "SHOWN", 2)
    gains = {"controller.K_sigma": [1000.0 + 100 * k for k in range(5)]}
    rows, table = sweep.run(short(0.05), vary=gains, out_dir=tmp_path / "api", build_dir=fmu_dir, workers=1,
                            keep_rows=False)   # over before the step: no metrics, a status not ok
    assert len(rows) == 2 and [r["status"] for r in sweep.read_table(table)] == ["no metrics"] * 5
    sc = json.loads((api.load_scenario().folder / "baseline.json").read_text())
    sc.update(signals={"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}},
              parameters={"plant.valve_dynamics": False}, stop_time=0.05, sweep=gains)
    (tmp_path / "sc.json").write_text(json.dumps(sc))
    status = cli.main(["sweep", str(tmp_path / "sc.json"), "--build-dir", str(fmu_dir), "--workers", "1",
                       "--out-dir", str(tmp_path / "cli")])
    errors = capsys.readouterr().err.splitlines()
    shown = [line for line in errors if line.startswith("hydraulic-vsc: run ") and " no metrics: " in line]
    assert status == 1 and len(shown) == 2
    assert f"hydraulic-vsc: and 3 more runs not ok (their rows are in {tmp_path / 'cli' / 'table.csv'})" in errors
    assert errors[-1].startswith("hydraulic-vsc: run failed: 5 of 5 runs failed")
