"""Columnar results (hydraulic_vsc.store): runs and sweep tables written as Parquet and read back."""
import subprocess
import sys

import numpy as np
import pytest

from hydraulic_vsc import api, store, sweep
from hydraulic_vsc.master import CosimError, Results

# values a float64 column must keep to the bit: signed zeros, subnormals, the extremes, a value that float32
# cannot hold, pi's last bits
AWKWARD = np.array([0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, 1e-300, 0.1,
                    np.pi, -np.e * 1e7, 123456789.123456789, 3.4028235677973366e38, -1.0 / 3.0])


def made_up(n=300, seed=0, complete=True):
    rng = np.random.default_rng(seed)
    t = 0.003 * np.arange(n)
    columns = {"plant.F": 1e3 * rng.standard_normal(n), "controller.sigma": rng.standard_normal(n) * 1e-3,
               "plant.p_i": 1e7 + rng.standard_normal(n), "edge.x": np.resize(AWKWARD, n),
               "controller.F_d": np.where(t >= 0.5, 1000.0, 0.0)}
    return Results(t, columns, complete, "" if complete else "plant: doStep returned error at t = 0.9 s",
                   units={"plant.F": "N", "controller.sigma": "N", "plant.p_i": "Pa", "edge.x": None,
                          "controller.F_d": "N"})


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def test_float64_round_trip_is_bit_exact(tmp_path):
    res = made_up(complete=False)
    back = store.read_run(store.write_run(res, tmp_path / "r.parquet"))
    assert list(back.columns) == list(res.columns)
    assert np.array_equal(bits(back.time), bits(res.time))
    for name, values in res.columns.items():
        assert np.array_equal(bits(back[name]), bits(values)), name
    assert back.units == res.units and not back.complete and back.error == res.error
    assert not list(tmp_path.glob(".*partial"))


def test_float32_within_its_precision_and_time_exact(tmp_path):
    res = made_up()
    res.columns["edge.x"] = np.resize(AWKWARD[np.abs(AWKWARD) < 3e38], len(res.time))   # float32's range
    back = store.read_run(store.write_run(res, tmp_path / "r.parquet", "float32"))
    assert np.array_equal(bits(back.time), bits(res.time))   # time is float64 always
    for name, values in res.columns.items():
        # the nearest float32 (numpy's own cast is the reference), i.e. within half a float32 ulp
        assert np.array_equal(back[name], values.astype(np.float32).astype(np.float64)), name
        normal = np.abs(values) >= np.finfo(np.float32).tiny
        assert np.all(np.abs(back[name] - values)[normal] <= 2.0**-24 * np.abs(values)[normal]), name
    assert store.read_run(store.write_run(res, tmp_path / "s.parquet")).columns["plant.F"].dtype == np.float64
    assert (tmp_path / "r.parquet").stat().st_size < 0.75 * (tmp_path / "s.parquet").stat().st_size


def test_a_real_run_as_parquet_equals_its_csv(tmp_path, fmu_dir):
    res = api.run("robustness-rig-noise", stop_time=0.6, build_dir=fmu_dir)
    csv = api.read_csv(api.write_csv(res, tmp_path / "r.csv"))
    back = store.read_results(store.write_run(res, tmp_path / "r.parquet"))
    for name in csv.names():
        assert np.array_equal(bits(back[name]), bits(csv[name])), name
    assert (tmp_path / "r.parquet").stat().st_size < 0.5 * (tmp_path / "r.csv").stat().st_size


def table_rows(n):
    return [{"run": i, "plant.beta": 6.89e8 + i * 1e6 / 3, "coupling": "jacobi" if i % 2 else "gauss-seidel",
             "plant.valve_dynamics": bool(i % 3), "status": "ok" if i % 5 else "failed",
             "overshoot_pct": None if i % 5 == 0 else 1.0 / (i + 1), "error": "" if i % 5 else "plant: boom",
             "file": f"runs/run-{i:03d}.parquet" if i % 5 else ""} for i in range(n)]


def test_sweep_table_reads_back_as_the_csv_table(tmp_path):
    rows, fields = table_rows(12), ["run", "plant.beta", "coupling", "plant.valve_dynamics", "status",
                                    "overshoot_pct", "error", "file"]
    from_csv = sweep.read_table(sweep.write_table(rows, ["plant.beta", "coupling", "plant.valve_dynamics"],
                                                  tmp_path / "t.csv"))
    from_parquet = store.read_table(store.write_table(rows, fields, tmp_path / "t.parquet"))
    assert [list(r) for r in from_parquet] == [fields] * len(rows)
    for a, b in zip(from_parquet, from_csv):
        assert {k: str(v) for k, v in a.items()} == {k: str(b[k]) for k in a}
        assert a["plant.beta"] == b["plant.beta"] and isinstance(a["run"], float)


def test_read_sweep_in_one_call_by_run_and_by_column(tmp_path):
    n = 40
    (tmp_path / "runs").mkdir()
    rows = []
    for i in range(n):
        file = f"runs/run-{i:03d}.parquet"
        if i != 7:   # run 7 kept nothing (failed before any row)
            store.write_run(made_up(50 + i, seed=i), tmp_path / file, run=i)
        rows.append({"run": i, "status": "ok", "file": "" if i == 7 else file})
    store.write_table(rows, ["run", "status", "file"], tmp_path / "table.parquet")
    store.write_run(made_up(10, seed=99), tmp_path / "runs" / "run-999.parquet", run=999)   # not in the table
    whole = store.read_sweep(tmp_path)
    assert whole.num_rows == sum(50 + i for i in range(n) if i != 7)
    assert set(whole.column("run").to_pylist()) == set(range(n)) - {7}
    some = store.read_sweep(tmp_path, columns=["plant.F"], runs=[3, 30])
    assert some.column_names == ["run", "time", "plant.F"]
    for i in (3, 30):
        mine = some.filter(np.asarray(some.column("run")) == i)
        assert np.array_equal(bits(mine.column("plant.F").to_numpy()), bits(made_up(50 + i, seed=i)["plant.F"]))
    with pytest.raises(CosimError, match="no signals kept for run"):
        store.read_sweep(tmp_path, runs=[7])
    with pytest.raises(CosimError, match="no signal plant.G"):
        store.read_sweep(tmp_path, columns=["plant.G"])


def test_bad_files_one_line_errors(tmp_path):
    (tmp_path / "x.parquet").write_text("not parquet")
    with pytest.raises(CosimError, match="cannot read results"):
        store.read_run(tmp_path / "x.parquet")
    with pytest.raises(CosimError, match="not a file"):
        store.read_run(tmp_path)
    with pytest.raises(CosimError, match="no signal nope"):
        store.write_run(made_up(), tmp_path / "y.parquet", columns=["nope"])


def test_cli_run_format_parquet_and_plot(tmp_path, fmu_dir):
    def cli(*args):
        return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args, "--build-dir", str(fmu_dir)]
                              if args[0] == "run" else [sys.executable, "-m", "hydraulic_vsc.cli", *args],
                              capture_output=True, text=True, cwd=tmp_path, timeout=300)
    done = cli("run", "--stop-time", "0.9", "--format", "parquet")
    assert done.returncode == 0, done.stderr
    assert "results in results.parquet" in done.stdout
    done = cli("run", "--stop-time", "0.9", "--out", "r.csv")
    assert done.returncode == 0, done.stderr
    a, b = store.read_results(tmp_path / "results.parquet"), store.read_results(tmp_path / "r.csv")
    assert all(np.array_equal(bits(a[c]), bits(b[c])) for c in b.names())
    done = cli("plot", "results.parquet", "--out", "f.png")
    assert done.returncode == 0 and (tmp_path / "f.png").stat().st_size > 0, done.stderr
    done = cli("run", "--stop-time", "0.9", "--precision", "float32")
    assert done.returncode == 2 and "--format parquet" in done.stderr
