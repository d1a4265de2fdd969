"""The Python API for co-simulation scripts; the CLI is a thin layer over it.

    from hydraulic_vsc import api
    sc = api.load_scenario()                       # the paper's step test
    res = api.run(sc, set={"controller.K_sigma": 3000}, coupling="jacobi")
    res["plant.F"], res["time"]                     # numpy arrays
"""
import csv
import dataclasses
import os
import warnings
from pathlib import Path

import numpy as np

from . import build as builder
from .files import StreamingCSV, stop_of
from .master import FMU, CoSimulation, CosimError, Results, RunFailed
from .scenario import Scenario, load as load_scenario

__all__ = ["load_scenario", "fmu_scenario", "fmpy_step", "run", "resolve_fmus", "export_ssp", "write_csv", "read_csv", "CosimError", "RunFailed",
           "Results", "Scenario"]


def project_models(scenario, swap=None):
    """The project's models (build.FMUS) the scenario's instances use, once swap has replaced some."""
    entries = [(swap or {}).get(instance) or entry for instance, entry in scenario.fmus.items()]
    return sorted({str(e) for e in entries if isinstance(e, str) and e in builder.FMUS})


def project_fmu(model, build_dir="build"):
    """The project's FMU `model` (FMI 2.0, or its FMI 3.0 edition, e.g. HydraulicActuator3), built when
    missing or stale."""
    fmi = 3 if model in builder.FMUS3 else 2
    return builder.ensure_built(build_dir, [model], fmi=fmi)[model][0]


def resolve_fmus(scenario, swap=None, build_dir="build"):
    """{instance: .fmu path}, building the project's FMUs (of either FMI version) when missing or stale; `swap`
    replaces entries."""
    swap = swap or {}
    paths = {}
    for instance, entry in scenario.fmus.items():
        entry = swap.get(instance) or entry
        if not isinstance(entry, (str, os.PathLike)):
            raise CosimError(f"fmus.{instance} must be a model name or a path to an .fmu file")
        if str(entry) in builder.FMUS + builder.FMUS3:
            paths[instance] = project_fmu(str(entry), build_dir)
        elif instance in swap:  # a swapped-in path is the user's, relative to where they are
            paths[instance] = Path(entry)
        else:
            paths[instance] = scenario.folder / entry
    for instance in swap:
        if instance not in scenario.fmus:
            raise CosimError(f"no FMU instance '{instance}' in the scenario (have {', '.join(scenario.fmus)})")
    return paths


def fmu_scenario(path, inputs=None):
    """A scenario of one FMU, run as fmpy's simulate_fmu runs it: the instance named after the file (MODEL
    for MODEL.fmu), the start and stop time of its DefaultExperiment (0 and 1 s where it gives none) and
    simulate_fmu's default communication step (fmpy_step); inputs: a CSV table of its inputs and tunable
    parameters (master.inputs)."""
    instance = Path(path).stem.replace(".", "_") or "fmu"
    md = FMU(path, instance).md
    experiment = md.defaultExperiment
    given = {key: float(getattr(experiment, key)) for key in ("startTime", "stopTime", "stepSize")
             if experiment is not None and getattr(experiment, key) not in (None, "")}
    start = given.get("startTime", 0.0)
    stop = given.get("stopTime", start + 1.0)
    return Scenario(fmus={instance: str(Path(path).resolve())}, start_time=start, stop_time=stop,
                    step=fmpy_step(md, start, stop), folder=Path.cwd(),
                    inputs={instance: str(Path(inputs).resolve())} if inputs else {},
                    description=f"{Path(path).name} alone")


def fmpy_step(md, start, stop):
    """The output interval fmpy's simulate_fmu takes for a co-simulation FMU when none is given, which is
    its communication step: FMI 3.0's fixedInternalStepSize, else the DefaultExperiment's stepSize, doubled
    until the span has at most 1000 of them; without either, fmpy's auto_interval of the span (500 to 1000
    steps of a round length)."""
    fixed = getattr(md.coSimulation, "fixedInternalStepSize", None)
    experiment = md.defaultExperiment
    step = fixed if fixed else experiment.stepSize if experiment is not None and experiment.stepSize else None
    if step is None:
        from fmpy.util import auto_interval
        return float(auto_interval(stop - start))
    step = float(step)
    while (stop - start) / step > 1000:
        step *= 2
    return step


def run(scenario=None, set=None, swap=None, step=None, stop_time=None, coupling=None, build_dir="build",
        verbose=False, names=None, scale=None, real_time=False, stream_to=None, isolate=False,
        timeout=None, feedthrough=None, tolerance=None) -> Results:
    """Run a scenario (a Scenario, a path or a shipped name; default the baseline).

    set: {"instance.name": value} overriding the scenario's parameters; swap: {"instance": "other.fmu"};
    names: {"instance": {"system name": "the FMU's name"}} added to the scenario's name maps;
    scale: {"instance.input": factor or (factor, offset)} for the connection into that input;
    real_time: pace the exchanges to the wall clock and count overruns (see CoSimulation.run);
    stream_to: a CSV path written as the run goes (files.StreamingCSV), also when the run fails part-way;
    isolate: each FMU in a worker process, so that a crashing FMU stops the run, not the caller; timeout:
    seconds an FMI call may take before its FMU is killed (implies isolate);
    feedthrough: {"instance": "none" | "all"} added to the scenario's (what an FMU's outputs depend on,
    when its model description is wrong or silent); tolerance: the FMUs' setupExperiment tolerance,
    over the scenario's and the DefaultExperiment's.
    Raises CosimError for bad input, RunFailed (with .results so far) when an FMU fails mid-run.
    """
    sc = adjusted(load_scenario(scenario), names, scale, feedthrough, tolerance)
    system = system_of(sc, resolve_fmus(sc, swap, build_dir), {**sc.parameters, **(set or {})}, verbose=verbose,
                       isolate=isolate, timeout=timeout)
    warn_unconnected(system)
    sink = StreamingCSV(stream_to) if stream_to is not None else None
    try:
        results = run_system(system, sc, step, stop_time, coupling, real_time, sink)
    except RunFailed as e:
        if sink is not None:
            sink.close(False, str(e))
        raise
    except BaseException:
        if sink is not None:
            sink.discard()
        raise
    if sink is not None:
        sink.close(note=results.stop_note())
    return results


def adjusted(sc, names=None, scale=None, feedthrough=None, tolerance=None):
    """The scenario with the caller's name maps, connection scaling, stated feedthrough and tolerance over its
    own (as api.run and sweep.run take them)."""
    return dataclasses.replace(sc, names=merge_names(sc.names, names), connections=scaled(sc.connections, scale),
                               feedthrough={**sc.feedthrough, **(feedthrough or {})},
                               tolerance=tolerance if tolerance is not None else sc.tolerance)


def system_of(sc, fmus, parameters=None, **options):
    """The CoSimulation of a scenario's system with the FMUs `fmus` ({instance: path}); options: verbose,
    isolate, timeout (CoSimulation)."""
    return CoSimulation(fmus, sc.connections, sc.signals, parameters, folder=sc.folder, names=sc.names,
                        events=sc.events, feedthrough=sc.feedthrough, inputs=sc.inputs, **options)


class UnconnectedInput(UserWarning):
    """An input that nothing drives keeps its start value for the whole run (CoSimulation.unconnected)."""


def warn_unconnected(system):
    """A warning (UnconnectedInput) for each input of `system` that nothing drives, naming the value it keeps."""
    for name, start, unit in system.unconnected():
        warnings.warn(UnconnectedInput(f"{name} is connected to nothing (no connection, signal, table or --set): "
                                       f"it keeps its start value, {start}{f' {unit}' if unit not in (None, '1') else ''}, "
                                       f"throughout"), stacklevel=2)


def run_system(system, sc, step=None, stop_time=None, coupling=None, real_time=False, sink=None):
    """Run `system` (system_of(sc, ...)) as the scenario says, step, stop time and coupling given over its own."""
    return system.run(step if step is not None else sc.step, stop_time if stop_time is not None else sc.stop_time,
                      sc.start_time, coupling or sc.coupling, real_time, sink, sc.tolerance, sc.loop_tolerance,
                      sc.loop_passes)


def export_ssp(scenario, out, set=None, swap=None, names=None, scale=None, build_dir="build"):
    """Write a scenario, with its FMUs, as an SSP 1.0 archive (see hydraulic_vsc.ssp); return its path. The
    signals' sources are SignalSource FMUs of FMI 3.0 when all the scenario's FMUs are, else of FMI 2.0."""
    from . import ssp
    sc = load_scenario(scenario)
    sc = adjusted(sc, names, scale)
    fmus = resolve_fmus(sc, swap, build_dir)
    fmi3 = bool(fmus) and all(FMU(path, instance).fmi3 for instance, path in fmus.items())
    source = project_fmu("SignalSource3" if fmi3 else "SignalSource", build_dir)
    return ssp.export(sc, fmus, source, out, parameters=set)


def scaled(connections, scale):
    """The connections with {"instance.input": factor or (factor, offset)} applied to those into the inputs."""
    scale = dict(scale or {})
    out = []
    for c in connections:
        dest = c["to"] if isinstance(c, dict) else c[1]
        if dest in scale:
            factor, offset = scale.pop(dest) if isinstance(scale[dest], (tuple, list)) else (scale.pop(dest), 0.0)
            source = c["from"] if isinstance(c, dict) else c[0]
            c = {"from": source, "to": dest, "factor": factor, "offset": offset}
        out.append(c)
    if scale:
        raise CosimError(f"no connection into {', '.join(sorted(scale))} to scale")
    return out


def merge_names(*maps):
    """Name maps {instance: {system name: FMU name}} merged, later ones winning per name."""
    merged = {}
    for m in maps:
        for instance, names in (m or {}).items():
            merged.setdefault(instance, {}).update(names)
    return merged


def write_csv(results: Results, path):
    """Write results as CSV (time, then one column per INSTANCE.VARIABLE), atomically, in the format of a
    streamed run (files.StreamingCSV): a run that stopped early ends with '# incomplete: REASON', one that an
    FMU ended with '# stopped by INSTANCE at t = T s'."""
    sink = StreamingCSV(path)
    sink.start(results.names())
    # whole-number columns as Python ints: a 64-bit one keeps all its digits beside float columns
    sink.write(results.time, np.column_stack([c.astype(object) if c.dtype.kind in "iu" else c
                                              for c in results.columns.values()]))
    sink.close(results.complete, results.error, results.stop_note())
    return Path(path)


def read_csv(path) -> Results:
    """Results from a CSV written by write_csv (a run's result file), with the FMU that ended it (stopped)."""
    path = Path(path)
    if not path.is_file():   # a device or a FIFO would be read for ever
        raise CosimError(f"cannot read results {path}: not a file")
    try:
        with open(path, newline="") as f:
            header = next(csv.reader(f), None)
            stopped = stop_of(line for line in f if line.startswith("#"))
        with warnings.catch_warnings():   # a file without rows gets this function's own error below
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise CosimError(f"cannot read results {path}: {getattr(e, 'strerror', None) or e}") from None
    if not header or header[0] != "time" or data.shape[1] != len(header) or len(data) < 2:
        raise CosimError(f"{path} is not a result file of this tool (time, then INSTANCE.VARIABLE columns)")
    return Results(data[:, 0], {name: data[:, i] for i, name in enumerate(header) if i}, stopped=stopped)
