"""What every run of a sweep shares, recorded beside its table (sweep.json), so that --resume keeps only the
runs that were made the same way.

A table row records a run's point (its axes) and its outcome, not the settings all the runs share: the
scenario (its connections, signals, events, stop time, step...), the parameters set over it, the FMUs' files
and what each run keeps. --resume compares them with the sweep's: other settings would mix runs of two
studies in one table, so it refuses them; another keep (signals, format, precision) leaves the earlier runs'
files short of what is now kept, so those runs are made again.
"""
import dataclasses
import json
from pathlib import Path

from ..files import atomic_open
from ..master import CosimError
from ..master.unzip import digest
from ..scenario import table_digests
from .table import same_setting

RECORD = "sweep.json"
VERSION = 1
# a scenario's fields that are not shared settings: the grid (compared point by point), words, and where its
# FMUs and tables are (an SSP archive's are in a new folder at every load): their contents are recorded instead
NOT_SHARED = ("sweep", "distributions", "description", "folder", "fmus")


def settings(sc, parameters, fmus, window, keep):
    """The settings a sweep's runs share, as plain JSON values: the scenario less its grid, the parameters,
    the FMUs' and the tables' content digests, the metrics' window and what each run keeps (signals in any
    order)."""
    shared = {f.name: getattr(sc, f.name) for f in dataclasses.fields(sc) if f.name not in NOT_SHARED}
    signals = keep.signals if isinstance(keep.signals, str) else sorted(keep.signals)
    return _plain({"version": VERSION, "scenario": shared, "parameters": parameters,
                   "fmus": {inst: digest(path) for inst, path in fmus.items()}, "files": table_digests(sc),
                   "window": window, "keep": {"signals": signals, "format": keep.format, "precision": keep.precision}})


def _plain(value):
    """value as JSON reads it back (tuples as lists, paths as text): what is compared with a recorded one."""
    return json.loads(json.dumps(value, sort_keys=True, default=str))


def write(out_dir, shared):
    with atomic_open(Path(out_dir) / RECORD) as f:
        json.dump(shared, f, indent=1, sort_keys=True)


def read(out_dir):
    """The settings recorded in out_dir, or None where there are none (a sweep of an earlier version)."""
    path = Path(out_dir) / RECORD
    if not path.is_file():
        return None
    try:
        recorded = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise CosimError(f"cannot read {path}: {' '.join(str(e).split())} (a damaged record of the earlier "
                         f"sweep: give --overwrite to start it again)") from None
    if not isinstance(recorded, dict) or recorded.get("version") != VERSION or \
            not all(isinstance(recorded.get(k), dict) for k in ("scenario", "parameters", "fmus")):
        raise CosimError(f"{path} is not a sweep record of this version of the tool")
    return recorded


def keeps_same(out_dir, shared):
    """Whether --resume may keep out_dir's runs: True if they were made with the settings `shared`, False if
    only what each run keeps differs (their files do not hold what is kept now); CosimError naming what
    differs if the runs were made otherwise. A folder without a record (an earlier version's) is taken as
    made with these settings."""
    recorded = read(out_dir)
    if recorded is None:
        return True
    differ = _differing("scenario", recorded["scenario"], shared["scenario"])
    differ += _differing("parameter", recorded["parameters"], shared["parameters"], same_setting)
    differ += _differing("FMU of", recorded["fmus"], shared["fmus"])
    differ += _differing("table", recorded.get("files", {}), shared["files"])
    if recorded.get("window") != shared["window"]:
        differ.append("metrics window")
    if differ:
        raise CosimError(f"--resume: the runs in {out_dir} were made with other settings ({', '.join(differ)}): "
                         f"give the same ones, or --overwrite, or another --out-dir")
    return recorded.get("keep") == shared["keep"]


def _differing(what, recorded, now, same=lambda a, b: a == b):
    """What of `what` differs between the recorded and the present {name: value} (same: their comparison; a
    name on one side only differs)."""
    return [f"{what} {k}" for k in sorted(set(recorded) | set(now))
            if k not in recorded or k not in now or not same(recorded[k], now[k])]
