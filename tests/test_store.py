"""Columnar results (hydraulic_vsc.store): runs and sweep tables written as Parquet and read back."""
import subprocess
import sys

import numpy as np
import pytest

from hydraulic_vsc import api, store, sweep
from hydraulic_vsc.analysis import metrics
from hydraulic_vsc.master import CosimError, Results

from test_resume import resumed
from test_sweep import short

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
    rows, axes = table_rows(12), ["plant.beta", "coupling", "plant.valve_dynamics"]
    writer = sweep.ResultWriter(tmp_path, axes)
    for row in reversed(rows):   # in any order, as runs end
        file = row.pop("file")
        writer.add(row)
        row["file"] = file
    writer.close()
    from_csv = sweep.read_table(tmp_path / "table.csv")
    from_parquet = store.read_table(tmp_path / "table.parquet")
    assert [list(r) for r in from_parquet] == [list(r) for r in from_csv]
    assert from_parquet == from_csv
    again = store.read_table(store.write_table(rows, list(from_csv[0]), tmp_path / "t.parquet"))
    for a, b in zip(again, rows):
        assert {k: str(v) for k, v in a.items()} == {k: str(b.get(k) or None) if b.get(k) in ("", None)
                                                     else str(float(b[k]) if k == "run" else b[k]) for k in a}
        assert a["plant.beta"] == b["plant.beta"]


def test_a_table_larger_than_a_batch_reads_back_as_its_csv(tmp_path, monkeypatch):
    # converted a few rows at a time: a column's type is decided over all its rows, not the first batch's
    # (here "error" is empty until run 11, "plant.beta" until run 6)
    monkeypatch.setattr(store, "TABLE_BATCH", 5)
    rows = [{"run": i, "plant.beta": 6.89e8 + i if i > 5 else None, "status": "ok",
             "error": "plant: boom" if i == 11 else "", "file": ""} for i in range(13)]
    writer = sweep.ResultWriter(tmp_path, ["plant.beta"])
    for row in rows:
        writer.add(dict(row))
    writer.close()
    import pyarrow.parquet as pq
    assert pq.ParquetFile(tmp_path / "table.parquet").metadata.num_row_groups == 3
    assert store.read_table(tmp_path / "table.parquet") == sweep.read_table(tmp_path / "table.csv")
    schema = pq.read_schema(tmp_path / "table.parquet")
    assert (schema.field("error").type, schema.field("plant.beta").type) == ("string", "double")



def test_int64_and_uint64_columns_keep_their_type_and_every_bit(tmp_path):
    from hydraulic_vsc.reuse import difference
    wide = {"w.i": np.array([2**63 - 1, -2**63, 0], np.int64), "w.u": np.array([2**64 - 1, 0, 2**53 + 1], np.uint64),
            "w.x": np.array([0.1, -0.0, np.nan])}
    res = Results(np.array([0.0, 0.1, 0.2]), wide, True, "")
    for precision in store.PRECISIONS:
        back = store.read_run(store.write_run(res, tmp_path / f"{precision}.parquet", precision))
        for name in ("w.i", "w.u"):
            assert back[name].dtype == wide[name].dtype and np.array_equal(back[name], wide[name])
    # a reset that changed only the lowest bit of an Int64 is caught (through float64 both are 2^63)
    off = Results(res.time, {**wide, "w.i": wide["w.i"] - np.array([1, 0, 0], np.int64)}, True, "")
    assert difference(res, res) is None and "w.i at t = 0 s" in difference(res, off)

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
    frame = whole.to_pandas()   # into pandas, as into pyarrow
    assert np.array_equal(bits(frame[frame["run"] == 3]["plant.F"].to_numpy()), bits(made_up(53, seed=3)["plant.F"]))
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
    # a sweep killed, or resumed and killed, before its end: its CSV table, newer than the Parquet one, is read
    import os
    writer = sweep.ResultWriter(tmp_path, [])
    for row in rows[:5]:
        writer.append(row)
    writer.finish()
    stamp = (tmp_path / "table.parquet").stat().st_mtime_ns + 10**9
    os.utime(tmp_path / "table.csv", ns=(stamp, stamp))
    assert set(store.read_sweep(tmp_path).column("run").to_pylist()) == {0, 1, 2, 3, 4}
    assert store.read_sweep(tmp_path, table="table.parquet").num_rows == whole.num_rows
    (tmp_path / "table.csv").write_text("run,status,file\n0,ok,runs/run-000.csv\n")
    with pytest.raises(CosimError, match="kept its runs as CSV"):
        store.read_sweep(tmp_path)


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
    done = cli("run", "--stop-time", "0.9", "--format", "parquet", "--out", "odd.csv")
    assert done.returncode == 2 and "names a CSV file" in done.stderr and not (tmp_path / "odd.csv").exists()


GAINS = {"controller.K_sigma": [1500.0, 2500.0, 3000.0]}


def test_sweep_keeps_the_row_some_signals_or_everything(tmp_path, fmu_dir):
    rows, table = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path / "row", build_dir=fmu_dir, workers=1)
    assert [r["file"] for r in rows] == ["", "", ""] and not any((tmp_path / "row" / "runs").iterdir())
    assert store.read_table(tmp_path / "row" / "table.parquet") == sweep.read_table(table)
    some = store.sweep_table(tmp_path / "row", columns=["reaching_time_s"], runs=[0, 2])   # by column and by run
    assert some.column_names == ["run", "reaching_time_s"] and some.column("run").to_pylist() == [0, 2]
    assert some.column("reaching_time_s").to_pylist() == [rows[0]["reaching_time_s"], rows[2]["reaching_time_s"]]
    frame = store.sweep_table(tmp_path / "row").to_pandas()
    assert list(frame["controller.K_sigma"]) == GAINS["controller.K_sigma"]
    everything, _ = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path / "all", build_dir=fmu_dir, workers=1,
                              keep=store.Keep(store.ALL))
    some, _ = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path / "some", build_dir=fmu_dir, workers=1,
                        keep=store.Keep("plant.F,controller.sigma"))
    small, _ = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path / "f32", build_dir=fmu_dir, workers=1,
                         keep=store.Keep(store.ALL, precision="float32"))
    for a, b, c, r in zip(everything, some, small, rows):
        assert {k: a[k] for k in metrics.NAMES} == {k: r[k] for k in metrics.NAMES}   # the same runs
        whole = store.read_results(tmp_path / "all" / a["file"])
        direct = api.run(short(0.6), set={"controller.K_sigma": a["controller.K_sigma"]}, build_dir=fmu_dir)
        assert whole.names() == direct.names()
        assert all(np.array_equal(bits(whole[n]), bits(direct[n])) for n in direct.names())
        part = store.read_results(tmp_path / "some" / b["file"])
        assert part.names() == ["time", "plant.F", "controller.sigma"]
        assert np.array_equal(bits(part["controller.sigma"]), bits(direct["controller.sigma"]))
        f32 = store.read_results(tmp_path / "f32" / c["file"])
        assert np.array_equal(f32["plant.F"], direct["plant.F"].astype(np.float32).astype(np.float64))
    got = store.read_sweep(tmp_path / "all", columns=["plant.F"], runs=[2])
    assert np.array_equal(bits(got.column("plant.F").to_numpy()),
                          bits(store.read_results(tmp_path / "all" / everything[2]["file"])["plant.F"]))
    with pytest.raises(CosimError, match="records no plant.G"):
        sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path / "bad", build_dir=fmu_dir, keep=store.Keep("plant.G"))


def test_resume_reads_the_parquet_table(tmp_path, fmu_dir):
    first, _ = sweep.run(short(0.6), vary={"controller.K_sigma": [1500.0, 2500.0]}, out_dir=tmp_path, build_dir=fmu_dir,
                         workers=1, keep=store.Keep(["plant.F"]))
    (tmp_path / "table.csv").unlink()   # only the Parquet table is left
    ran = []
    rows, _ = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path, build_dir=fmu_dir, workers=1, resume=True,
                        keep=store.Keep(["plant.F"]), progress=lambda done, total, row: ran.append(row["run"]))
    assert ran == [2] and [r["file"] for r in rows[:2]] == [r["file"] for r in first]
    assert rows[1]["reaching_time_s"] == first[1]["reaching_time_s"]
    # a sweep that now keeps more, or at another precision, or in another format, reruns the runs whose files do
    # not hold it; one that keeps the row only keeps every run
    for keep in (store.Keep(store.ALL), store.Keep(store.ALL, precision="float32"), store.Keep(store.ALL, "csv")):
        ran.clear()
        rows, _ = sweep.run(short(0.6), vary=GAINS, out_dir=tmp_path, build_dir=fmu_dir, workers=1, resume=True,
                            keep=keep, progress=lambda done, total, row: ran.append(row["run"]))
        assert sorted(ran) == [0, 1, 2]
        assert store.read_results(tmp_path / rows[0]["file"]).names() == api.run(short(0.6), build_dir=fmu_dir).names()
    assert resumed(short(0.6), tmp_path, fmu_dir, vary=GAINS) == []


def test_cli_sweep_keep_and_plot(tmp_path, fmu_dir):
    import json
    sc = dict(fmus={"plant": "HydraulicActuator", "controller": "VSCForceController"},
              connections=[["plant.F", "controller.F"], ["plant.v", "controller.v"], ["plant.p_i", "controller.p_i"],
                           ["plant.p_o", "controller.p_o"], ["controller.u", "plant.u"]],
              signals={"controller.F_d": {"type": "step", "time": 0.1, "initial": 0.0, "final": 1000.0}},
              parameters={"plant.valve_dynamics": False}, stop_time=0.6, sweep={"controller.K_sigma": [1500, 3000]})
    (tmp_path / "s.json").write_text(json.dumps(sc))

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *args], capture_output=True, text=True,
                              cwd=tmp_path, timeout=300)
    done = cli("sweep", "s.json", "--build-dir", str(fmu_dir), "--out-dir", "row", "--workers", "1")
    assert done.returncode == 0, done.stderr
    done = cli("sweep", "s.json", "--build-dir", str(fmu_dir), "--out-dir", "row", "--resume", "--overwrite")
    assert done.returncode == 2 and "give one" in done.stderr and (tmp_path / "row" / "table.csv").is_file()
    done = cli("plot", "row", "--out", "row.png")
    assert done.returncode == 2 and "kept no run's signals" in done.stderr and "Traceback" not in done.stderr
    done = cli("sweep", "s.json", "--build-dir", str(fmu_dir), "--out-dir", "p", "--plot", "p.png", "--workers", "1",
               "--precision", "float32")
    assert done.returncode == 0 and (tmp_path / "p.png").stat().st_size > 0, done.stderr
    assert store.read_run(tmp_path / "p" / "runs" / "run-000.parquet").names() == ["time", *sweep.PLOT_SIGNALS]
    done = cli("plot", "p/table.parquet", "--out", "again.png")
    assert done.returncode == 0, done.stderr
    done = cli("plot", "p/runs/run-000.parquet", "--components", "--out", "c.png")   # kept no part of u
    assert done.returncode == 2 and "has none of controller.u_c" in done.stderr and "Traceback" not in done.stderr
    done = cli("sweep", "s.json", "--build-dir", str(fmu_dir), "--out-dir", "f32", "--precision", "float32")
    assert done.returncode == 2 and "keeps the table row only" in done.stderr and not (tmp_path / "f32").exists()
    done = cli("sweep", "s.json", "--build-dir", str(fmu_dir), "--keep", "plant.G")
    assert done.returncode == 2 and "records no plant.G" in done.stderr and len(done.stderr.splitlines()) == 1


def test_a_folder_without_a_sweep_table_is_one_line(tmp_path):
    for read in (store.read_sweep, store.sweep_table):
        with pytest.raises(CosimError, match=r"holds no sweep table \(table.csv or table.parquet\)$"):
            read(tmp_path)
