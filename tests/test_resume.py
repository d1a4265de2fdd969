"""--resume: the runs an earlier table records as done are kept (their rows read again as the new table needs
them), the others made; runs made with other settings are refused, naming what differs."""
import pytest

from hydraulic_vsc import api, store, sweep
from hydraulic_vsc.analysis import metrics
from hydraulic_vsc.master import CosimError

from test_sweep import short


def test_resume_runs_again_a_row_cut_short(tmp_path):
    # a client killed as it wrote run 1's row left "3" of its reaching time and nothing after: not done
    fields = sweep.table.fields(["plant.beta"])
    done = ["0", "1.0", "ok", *["3.4"] * len(metrics.NAMES), "", ""]
    (tmp_path / sweep.TABLE).write_text(",".join(fields) + "\n" + ",".join(done) + "\n\n1,2.0,ok,3")
    kept = dict(sweep.done_before(tmp_path, [{"plant.beta": 1.0}, {"plant.beta": 2.0}]).take())
    assert list(kept) == [0] and kept[0]["reaching_time_s"] == 3.4 and kept[0]["file"] == ""
    assert [r["run"] for r in sweep.read_table(tmp_path / sweep.TABLE)] == [0.0, 1.0]   # the blank line skipped
    (tmp_path / sweep.TABLE).write_bytes(b"run,file\n\x8a\xff\x00")   # not text: one line, not a traceback
    with pytest.raises(CosimError, match="cannot read sweep table .*table.csv: 'utf-8' codec"):
        sweep.done_before(tmp_path, [{"plant.beta": 1.0}])


def test_resume_runs_only_what_is_missing(tmp_path, fmu_dir):
    vary = {"controller.K_sigma": [1500.0, 2000.0, 3000.0]}
    first, table = sweep.run(short(), vary={"controller.K_sigma": [1500.0, 2000.0]}, out_dir=tmp_path,
                             build_dir=fmu_dir, workers=1, keep=store.Keep(store.ALL))
    stamp = (tmp_path / first[0]["file"]).stat().st_mtime_ns
    ran = []
    rows, _ = sweep.run(short(), vary=vary, out_dir=tmp_path, build_dir=fmu_dir, workers=1, resume=True,
                        progress=lambda done, total, row: ran.append((done, total)), keep=store.Keep(store.ALL))
    assert ran == [(3, 3)]   # only the missing third run
    assert (tmp_path / first[0]["file"]).stat().st_mtime_ns == stamp
    assert [r["controller.K_sigma"] for r in rows] == [1500.0, 2000.0, 3000.0]
    assert rows[0]["reaching_time_s"] == pytest.approx(first[0]["reaching_time_s"], rel=1e-12)
    again, _ = sweep.run(short(), vary={"controller.K_sigma": [2500.0, 2000.0, 3000.0]}, out_dir=tmp_path,
                         build_dir=fmu_dir, workers=1, resume=True)
    assert again[0]["controller.K_sigma"] == 2500.0 and again[0]["reaching_time_s"] != rows[0]["reaching_time_s"]


@pytest.mark.parametrize("source", ["parquet", "csv"])
def test_resume_reads_the_kept_rows_again_as_the_table_needs_them(tmp_path, fmu_dir, source):
    """keep_rows=False (the command line's): the rows kept are not held but read again from the earlier table
    (its CSV one from a copy, as the new table is written over it), and written as they were, in their place."""
    import os
    gains = [1500.0, 2000.0, 2500.0, 3000.0]
    sweep.run(short(0.3), vary={"controller.K_sigma": gains[:3]}, out_dir=tmp_path, build_dir=fmu_dir, workers=1)
    before = (tmp_path / sweep.TABLE).read_text().splitlines()
    if source == "csv":   # newer than the Parquet one: the table a killed client leaves
        os.utime(tmp_path / sweep.COLUMNAR, ns=(0, 0))
    kept = sweep.done_before(tmp_path, sweep.grid(short(0.3), {"controller.K_sigma": gains}))
    assert len(kept) == 3 and kept.held is None and [i in kept for i in range(4)] == [True] * 3 + [False]
    ran = []
    sweep.run(short(0.3), vary={"controller.K_sigma": gains}, out_dir=tmp_path, build_dir=fmu_dir, workers=1,
              resume=True, keep_rows=False, progress=lambda done, total, row: ran.append(row["run"]))
    after = (tmp_path / sweep.TABLE).read_text().splitlines()
    assert ran == [3] and after[:4] == before and len(after) == 5 and ",ok," in after[4]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs", "sweep.json", "table.csv", "table.parquet"]


def test_resume_holds_the_rows_of_a_table_not_in_run_order(tmp_path):
    fields = sweep.table.fields(["plant.beta"])
    done = [*["3.4"] * len(metrics.NAMES), "", ""]
    rows = [["1", "2.0", "ok", *done], ["0", "1.0", "ok", *done]]
    (tmp_path / sweep.TABLE).write_text("\n".join(",".join(r) for r in [fields, *rows]) + "\n")
    kept = sweep.done_before(tmp_path, [{"plant.beta": 1.0}, {"plant.beta": 2.0}])
    assert kept.held is not None and [i for i, _ in kept.take()] == [0, 1]


def resumed(scenario, out_dir, fmu_dir, **options):
    """The runs a --resume of the sweep in out_dir made again (on one worker), in the order they ended."""
    ran = []
    sweep.run(scenario, out_dir=out_dir, build_dir=fmu_dir, workers=1, resume=True,
              progress=lambda done, total, row: ran.append(row["run"]), **options)
    return ran


def test_resume_refuses_runs_made_with_other_settings(tmp_path, fmu_dir):
    import shutil
    import zipfile
    gains = {"controller.K_sigma": [1500.0, 2500.0]}
    sweep.run(short(0.6), vary=gains, out_dir=tmp_path / "s", build_dir=fmu_dir, workers=1)
    other = tmp_path / "HydraulicActuator.fmu"   # the same model, another file: another FMU for all a sweep knows
    shutil.copy(sweep.api.project_fmu("HydraulicActuator", fmu_dir), other)
    with zipfile.ZipFile(other, "a") as z:
        z.writestr("documentation/note.txt", "a copy")
    for changed, named in ((dict(scenario=short(0.8)), "scenario stop_time"),
                           (dict(set={"plant.k_e": 150e3}), "parameter plant.k_e"),
                           (dict(swap={"plant": str(other)}), "FMU of plant")):
        with pytest.raises(CosimError, match=f"made with other settings \\({named}\\)"):
            resumed(changed.pop("scenario", short(0.6)), tmp_path / "s", fmu_dir, vary=gains, **changed)
    assert resumed(short(0.6), tmp_path / "s", fmu_dir, vary=gains) == []   # the same settings: every run kept
    (tmp_path / "s" / sweep.COLUMNAR).write_text("damaged")   # newer than table.csv: the CSV one is read instead
    assert resumed(short(0.6), tmp_path / "s", fmu_dir, vary=gains) == []
    (tmp_path / "s" / sweep.record.RECORD).write_text("{")
    with pytest.raises(CosimError, match="cannot read .*sweep.json"):
        resumed(short(0.6), tmp_path / "s", fmu_dir, vary=gains)


def test_resume_knows_tables_by_content_numbers_by_value_and_kept_signals_in_any_order(tmp_path, fmu_dir):
    table = tmp_path / "fd.csv"
    table.write_text("time,value\n0,0\n0.1,1000\n")
    sc = short(0.6)
    sc.signals = {"controller.F_d": {"type": "table", "file": "fd.csv", "interpolation": "hold"}}
    sc.folder = tmp_path
    gains = {"controller.K_sigma": [1500.0, 2500.0]}
    sweep.run(sc, vary=gains, set={"plant.beta": "7e8"}, out_dir=tmp_path / "s", build_dir=fmu_dir, workers=1,
              keep=store.Keep(["plant.F", "controller.u"]))
    # the same value written another way, the kept signals in another order: every run kept
    assert resumed(sc, tmp_path / "s", fmu_dir, vary=gains, set={"plant.beta": 700000000.0},
                   keep=store.Keep(["controller.u", "plant.F"])) == []
    table.write_text("time,value\n0,0\n0.1,3000\n")   # another reference in the same file
    with pytest.raises(CosimError, match=r"other settings \(table fd.csv\)"):
        resumed(sc, tmp_path / "s", fmu_dir, vary=gains, set={"plant.beta": 7e8},
                keep=store.Keep(["plant.F", "controller.u"]))
    # an SSP archive unpacks to a new folder at every load: its runs are resumed all the same
    archive = api.export_ssp(short(0.6), tmp_path / "system.ssp", build_dir=fmu_dir)
    sweep.run(str(archive), vary=gains, out_dir=tmp_path / "ssp", build_dir=fmu_dir, workers=1)
    assert resumed(str(archive), tmp_path / "ssp", fmu_dir, vary=gains) == []
