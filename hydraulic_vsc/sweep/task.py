"""One run of a sweep, where it runs (a worker process, a Dask worker, or the sweep's own process): its
table row and its columns, given back to the sweep, which writes them (table.ResultWriter).

A worker keeps its system (the FMUs opened, the connections checked) from run to run; a changed FMU file
or another system makes a new one.
"""
import pickle

from .. import api
from ..analysis import metrics
from ..master import CosimError, Interrupted, RunFailed
from ..master.unzip import digest
from ..scenario import table_digests
from .points import split_point
from .table import NOT_RUN, run_status, succeeded

_SYSTEM = {}   # this worker's system, by what defines it: its FMUs opened once, for all the sweep's runs


def forget_system():
    """Drop this worker's system, freeing the instances it keeps for reset."""
    for system in _SYSTEM.values():
        system.close()
    _SYSTEM.clear()


def _system(scenario, fmus, isolation, reuse=frozenset()):
    """The CoSimulation of the sweep's system in this worker: made at its first run, then reused, so a run
    neither rereads the model descriptions nor checks the connections again (the FMUs stay unzipped too,
    see master.fmu), and the instances of `reuse` are reset for the next run instead of made anew
    (hydraulic_vsc.reuse). A changed FMU file or table (its content's digest, not its time stamp: a copy keeps
    the time) or another system makes a new one."""
    key = pickle.dumps((sorted((k, str(v), digest(v)) for k, v in fmus.items()), scenario.connections,
                        scenario.signals, str(scenario.folder), scenario.names, scenario.events,
                        scenario.feedthrough, scenario.inputs, table_digests(scenario), isolation, sorted(reuse)))
    if key not in _SYSTEM:
        forget_system()
        _SYSTEM[key] = api.system_of(scenario, fmus, **isolation)
        _SYSTEM[key].keep_instances(reuse)
    system = _SYSTEM[key]
    for fmu in system.fmus.values():
        fmu.log.clear()   # each run's results carry its own log
    return system


def run_point(task):
    """(table row, Results to write or None) of one grid point. A run stopped by a stop request (Ctrl-C,
    SIGTERM) is recorded as not run, without its rows."""
    index, scenario, parameters, point, fmus, window, isolation, reuse, keep = task
    settings, options = split_point(point)
    row = {"run": index, **point, "status": "ok", "error": ""}
    results = None
    try:
        system = _system(scenario, fmus, isolation, reuse)
        system.parameters = system.checked({**parameters, **settings})
        results = api.run_system(system, scenario, options.get("step"), options.get("stop_time"),
                                 options.get("coupling"))
    except Interrupted:
        forget_system()
        return {**row, "status": NOT_RUN, "error": "interrupted"}, None
    except RunFailed as e:
        results, row["status"], row["error"] = e.results, "failed", str(e)
    except CosimError as e:
        row["status"], row["error"] = "failed", str(e)
    except BaseException:   # a surprise (a bug, an OSError): no system is kept after it
        forget_system()
        raise
    else:
        row["status"] = run_status(results)
    if not succeeded(row["status"]):
        forget_system()   # a failed FMU starts the next run afresh
    if succeeded(row["status"]) and metrics.applies(results):   # a system of other FMUs has no metrics
        try:
            row.update(metrics.of_results(results, window))
        except CosimError as e:
            row["status"], row["error"] = "no metrics", str(e)
    return row, keep.select(results)   # what is written: no more than is kept travels back
