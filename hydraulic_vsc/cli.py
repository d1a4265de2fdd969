"""hydraulic-vsc: build the FMUs, run scenarios, inspect FMUs. A thin layer over hydraulic_vsc.api.

Exit status: 0 done, 1 the run failed part-way (the rows computed so far are written), 2 bad input.
"""
import argparse
import atexit
import json
import os
import signal
import sys
import time
from pathlib import Path

from . import api, build as builder, sweep
from .analysis import metrics, plots, targets
from .files import atomic_open
from .master import COUPLINGS, CosimError, Interrupted, RunFailed, request_stop
from .scenario import BASELINE


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        print(f"hydraulic-vsc: error: {message} (see hydraulic-vsc {self.prog.split()[-1]} --help)"
              if " " in self.prog else f"hydraulic-vsc: error: {message}", file=sys.stderr)
        sys.exit(2)


def _assignment(text):
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected INSTANCE.NAME=VALUE, got {text!r}")
    return name.strip(), value.strip()


def _number(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _count(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _isolation_options(p):
    p.add_argument("--isolate", action="store_true",
                   help="run each FMU in a worker process of its own: an FMU that crashes stops the run, "
                        "not the master")
    p.add_argument("--timeout", type=_number, metavar="SECONDS",
                   help="stop the run if one FMI call takes longer (the FMU's worker is killed; implies --isolate)")


def _axis(text):
    name, value = _assignment(text)
    values = [v.strip() for v in value.split(",")]
    if not all(values):
        raise argparse.ArgumentTypeError(f"expected INSTANCE.NAME=A,B,C, got {text!r}")
    return name, values


def _solver_options(p, single=False):
    if single:
        p.add_argument("--fmu", metavar="MODEL.fmu", help="run this one FMU (instead of a scenario), with the step "
                                                          "and stop time of its DefaultExperiment unless given")
        p.add_argument("--input", metavar="MODEL_in.csv", help="with --fmu: a CSV table of its inputs and tunable "
                                                               "parameters (time, then a column per variable)")
    p.add_argument("--feedthrough", action="append", default=[], type=_assignment, metavar="INSTANCE=none|all",
                   help="what the FMU's outputs depend on directly, over its model description: none (skip the "
                        "algebraic loop an FMU silent on it makes) or all inputs (repeatable)")
    p.add_argument("--tolerance", type=_number, help="relative tolerance for every FMU's setupExperiment "
                                                     "(default: the scenario's, else each FMU's DefaultExperiment's)")


def _solver(args):
    """The keyword arguments of api.run and sweep.run that _solver_options gives."""
    return dict(feedthrough=dict(args.feedthrough), tolerance=args.tolerance)


def _system_options(p):
    p.add_argument("scenario", nargs="?", help="a scenario JSON file or a shipped scenario name (default: baseline)")
    p.add_argument("--plant", help="an FMI 2.0 co-simulation FMU to use as the plant")
    p.add_argument("--controller", help="an FMI 2.0 co-simulation FMU to use as the controller")
    p.add_argument("--set", action="append", default=[], type=_assignment, metavar="INSTANCE.NAME=VALUE",
                   help="set a parameter of an FMU by its FMI name, e.g. plant.beta=7e8 (repeatable)")
    p.add_argument("--map", action="append", default=[], type=_assignment, metavar="INSTANCE.NAME=FMU_NAME",
                   help="the swapped-in FMU calls NAME FMU_NAME, e.g. plant.F=force (repeatable)")
    p.add_argument("--scale", action="append", default=[], type=_assignment, metavar="INSTANCE.INPUT=FACTOR[,OFFSET]",
                   help="scale the connection into INPUT: input = FACTOR * source + OFFSET, e.g. "
                        "controller.F=1000 for a plant in kN (repeatable)")
    p.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")


def _scale(args):
    scale = {}
    for name, text in args.scale:
        parts = text.split(",")
        try:
            if len(parts) > 2:
                raise ValueError
            scale[name] = (float(parts[0]), float(parts[1]) if len(parts) == 2 else 0.0)
        except ValueError:
            raise CosimError(f"--scale {name}={text}: expected FACTOR or FACTOR,OFFSET") from None
    return scale


def _system(args):
    """The keyword arguments of api.run, sweep.run and api.export_ssp that _system_options gives."""
    return dict(set=dict(args.set), swap=_swap(args), names=_names(args), scale=_scale(args), build_dir=args.build_dir)


def _swap(args):
    return {k: v for k, v in (("plant", args.plant), ("controller", args.controller)) if v}


def _names(args):
    names = {}
    for name, fmu_name in args.map:
        instance, sep, variable = name.partition(".")
        if not sep or not variable:
            raise CosimError(f"--map {name}={fmu_name}: expected INSTANCE.NAME=FMU_NAME")
        names.setdefault(instance, {})[variable] = fmu_name
    return names


def parser():
    p = _Parser(prog="hydraulic-vsc", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build", help="build the project's FMUs (HydraulicActuator, VSCForceController, "
                                     "SignalSource) into build/")
    b.add_argument("--out-dir", default="build", help="folder for the FMUs (default: build)")
    b.add_argument("--fmi3", action="store_true",
                   help="also build the FMI 3.0 plant, OUT_DIR/fmi3/HydraulicActuator3.fmu (needs pythonfmu3)")

    r = sub.add_parser("run", help="run a scenario (default: the paper's step test) and write a CSV")
    _system_options(r)
    r.add_argument("--step", type=_number, help="exchange step in s (default: the scenario's, 0.003)")
    r.add_argument("--stop-time", type=_number, help="stop time in s (default: the scenario's)")
    r.add_argument("--coupling", choices=COUPLINGS, help="gauss-seidel (default) or jacobi; see README")
    _solver_options(r, single=True)
    r.add_argument("--out", default="results.csv", help="result CSV (default: results.csv)")
    r.add_argument("--real-time", action="store_true",
                   help="pace the exchanges to the wall clock (hardware-in-the-loop style) and report overruns")
    _isolation_options(r)
    r.add_argument("--metrics", metavar="FILE.json", help="write the step-response metrics (README) as JSON")
    r.add_argument("--plot", metavar="FILE.png", help="draw F, u_c, u_n and u against time")

    w = sub.add_parser("sweep", help="run a grid of settings on all cores; write a table of settings and metrics")
    _system_options(w)
    w.add_argument("--vary", action="append", default=[], type=_axis, metavar="INSTANCE.NAME=A,B,C",
                   help="an axis of the grid (repeatable); also step=..., stop_time=..., coupling=...")
    w.add_argument("--sample", type=_count, metavar="N",
                   help="N draws from the scenario's distributions (normal, uniform) at each grid point")
    w.add_argument("--seed", type=int, default=0, help="the random seed of --sample (default 0)")
    w.add_argument("--dask", metavar="ADDRESS", help="run on a Dask distributed scheduler, e.g. tcp://host:8786 "
                                                     "(pip install 'hydraulic-vsc[dask]')")
    w.add_argument("--out-dir", default="sweep", help="folder for table.csv and runs/ (default: sweep)")
    w.add_argument("--resume", action="store_true", help="skip the runs OUT_DIR/table.csv already has as done")
    w.add_argument("--workers", type=_count, help="worker processes (default: all cores)")
    w.add_argument("--plot", metavar="FILE.png", help="draw F and sigma against time for every run")
    _isolation_options(w)
    _solver_options(w)

    pl = sub.add_parser("plot", help="draw result CSVs, or a sweep's table, as a PNG")
    pl.add_argument("inputs", nargs="+", help="result CSV files, or a sweep's folder or table.csv")
    pl.add_argument("--out", default="figure.png", help="the PNG (default: figure.png)")
    pl.add_argument("--components", action="store_true", help="draw u_c, u_n and u of one run")
    pl.add_argument("--title", default="", help="a title for the figure")

    rp = sub.add_parser("report", help="rerun the paper's experiments and write docs/REPRODUCTION.md and figures")
    rp.add_argument("--out", default="docs/REPRODUCTION.md", help="the report (default: docs/REPRODUCTION.md)")
    rp.add_argument("--workers", type=_count, help="worker processes (default: all cores)")
    rp.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")

    bn = sub.add_parser("bench", help="measure a run's cost, where an exchange step's time goes, the plant "
                                       "against a C plant FMU, and integrator designs (about a minute)")
    bn.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")

    x = sub.add_parser("export-ssp", help="write a scenario and its FMUs as an SSP 1.0 archive")
    _system_options(x)
    x.add_argument("--out", default="system.ssp", help="the archive (default: system.ssp)")

    v = sub.add_parser("validate", help="check an FMU or an SSP archive: fmpy, fmu-manipulation-toolbox, the "
                                        "project's interface check (exit status 1 if any problem)")
    v.add_argument("path", help="an .fmu or .ssp file")

    i = sub.add_parser("info", help="print an FMU's interface")
    i.add_argument("fmu", help="path to an .fmu file")

    for s in (b, r, i):
        s.add_argument("-v", "--verbose", action="store_true", help="show the FMUs' own log messages")
    return p


def cmd_build(args):
    for path, _ in builder.ensure_built(args.out_dir, force=True).values():
        print(f"built {path}")
    if args.fmi3:
        for model in builder.FMUS3:
            print(f"built {builder.build(model, args.out_dir, fmi=3)}")


def cmd_run(args):
    started = time.perf_counter()
    if args.input and not args.fmu:
        raise CosimError("--input is the table of the FMU given with --fmu")
    if args.fmu and args.scenario:
        raise CosimError(f"give a scenario or --fmu, not both (got {args.scenario} and --fmu {args.fmu})")
    try:
        results = api.run(api.fmu_scenario(args.fmu, args.input) if args.fmu else args.scenario, **_system(args),
                          step=args.step, stop_time=args.stop_time, coupling=args.coupling, verbose=args.verbose,
                          real_time=args.real_time, stream_to=args.out, isolate=args.isolate, timeout=args.timeout,
                          **_solver(args))
    except RunFailed as e:
        if len(e.results.time):
            print(f"hydraulic-vsc: {len(e.results.time)} rows up to t = {e.results.time[-1]:.6g} s "
                  f"written to {args.out} (incomplete)", file=sys.stderr)
        raise
    elapsed = time.perf_counter() - started
    values = None
    try:
        if args.metrics or metrics.applies(results):   # a system of other FMUs has no metrics
            values = metrics.of_results(results)
    except CosimError as e:   # e.g. no reference step: the run itself is fine
        if args.metrics:
            raise
        print(f"hydraulic-vsc: no metrics: {e}", file=sys.stderr)
    if args.metrics:
        with atomic_open(args.metrics) as f:
            json.dump(values, f, indent=2)
            f.write("\n")
    if args.plot:
        plots.components(results, args.plot, title=args.scenario or BASELINE)
    print(summary(results, args, elapsed, values))


def summary(results, args, elapsed, values):
    t = results.time
    lines = [f"{len(t)} exchange points, t = {t[0]:g} .. {t[-1]:g} s, step {t[1] - t[0]:g} s; "
             f"{elapsed:.2f} s wall ({(t[-1] - t[0]) / elapsed:.1f}x real time); results in {args.out}",
             f"{'signal':<22}{'initial':>14}{'final':>14}{'min':>14}{'max':>14}"]
    for name, y in results.columns.items():
        lines.append(f"{name:<22}{y[0]:>14.6g}{y[-1]:>14.6g}{y.min():>14.6g}{y.max():>14.6g}")
    lines += [f"algebraic loop {loop}: solved at every exchange, in at most {passes} pass(es)"
              for loop, passes in results.loops]
    if results.unrecorded:
        lines.append(f"outputs not recorded (not numbers): {', '.join(results.unrecorded)}")
    if args.real_time:
        lines.append(f"real time: {results.overruns} exchange(s) more than one step late"
                     + (f", the worst {results.worst_late_s * 1e3:.2f} ms" if results.overruns else ""))
    if values:
        lines.append("metrics (after the reference step): " + ", ".join(
            f"{k} {'-' if v is None else f'{v:.4g}'}" for k, v in values.items()))
        lines += targets.summary_lines(values, args.scenario, results[metrics.SIGNALS['F_d']])
    return "\n".join(lines)


def _progress(done, total, row):
    width = 30
    bar = "#" * (width * done // total) + "." * (width - width * done // total)
    end = "\n" if done == total or not sys.stderr.isatty() else ""
    print(f"\r[{bar}] {done}/{total} runs" + (f" (run {row['run']} {row['status']})" if row["status"] != "ok" else ""),
          end=end, file=sys.stderr, flush=True)


def dask_client(address):
    try:
        from distributed import Client
    except ImportError:
        raise CosimError("--dask needs dask's distributed package: pip install 'hydraulic-vsc[dask]'") from None
    try:
        return Client(address, timeout=10)
    except (OSError, TimeoutError, ValueError) as e:
        raise CosimError(f"cannot reach the Dask scheduler at {address}: {e}") from None


def cmd_sweep(args):
    client = dask_client(args.dask) if args.dask else None
    try:
        rows, table = sweep.run(args.scenario, vary=dict(args.vary), **_system(args), sample=args.sample or 0,
                                seed=args.seed, out_dir=args.out_dir, workers=args.workers, progress=_progress,
                                executor=client.get_executor() if client else None, resume=args.resume, isolate=args.isolate, timeout=args.timeout,
                                **_solver(args))
    finally:
        if client:
            client.close()
    failed = [r for r in rows if r["status"] != "ok"]
    for r in failed:
        print(f"hydraulic-vsc: run {r['run']} {r['status']}: {r['error']}", file=sys.stderr)
    if args.plot:
        sweep.plot(table, args.plot, title=args.scenario or BASELINE)
    print(f"{len(rows)} runs, {len(rows) - len(failed)} ok; table in {table}")
    if failed:
        raise RunFailed(f"{len(failed)} of {len(rows)} runs failed (see {table})", None)


def cmd_plot(args):
    inputs = [Path(p) for p in args.inputs]
    if len(inputs) == 1 and (inputs[0].is_dir() or inputs[0].name == sweep.TABLE):
        table = inputs[0] / sweep.TABLE if inputs[0].is_dir() else inputs[0]
        print(f"wrote {sweep.plot(table, args.out, args.title)}")
        return
    runs = [(p.stem, api.read_csv(p)) for p in inputs]
    if args.components:
        if len(runs) != 1:
            raise CosimError("--components draws one run: give one result CSV")
        path = plots.components(runs[0][1], args.out, args.title)
    else:
        path = plots.responses(runs, args.out, args.title)
    print(f"wrote {path}")


def cmd_bench(args):
    from . import bench
    print("\n".join(bench.run(args.build_dir)))


def cmd_export_ssp(args):
    path = api.export_ssp(args.scenario, args.out, **_system(args))
    print(f"wrote {path}")


def cmd_validate(args):
    from . import validate
    text, problems = validate.render(validate.validate(args.path))
    print(text)
    print(f"{problems} problem(s)" if problems else "no problems")
    if problems:
        raise RunFailed(f"{args.path}: {problems} problem(s)", None)


def cmd_report(args):
    from .analysis import report   # here, not at the top: it pulls in scipy.optimize, which no other command needs
    path = report.write(args.out, workers=args.workers, build_dir=args.build_dir, progress=_progress)
    print(f"wrote {path}")


def cmd_info(args):
    from . import validate
    print(validate.describe(args.fmu))


def _stop(signum, frame):
    """SIGTERM and the first Ctrl-C end a run after the current exchange: the rows so far are written,
    marked incomplete. A second one interrupts at once."""
    if _stop.requested:
        raise KeyboardInterrupt
    _stop.requested = True
    request_stop()


_stop.requested = False


def main(argv=None):
    args = parser().parse_args(argv)
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, _stop)
    try:
        {"build": cmd_build, "run": cmd_run, "sweep": cmd_sweep, "plot": cmd_plot, "report": cmd_report,
         "export-ssp": cmd_export_ssp, "validate": cmd_validate, "bench": cmd_bench,
         "info": cmd_info}[args.command](args)
    except Interrupted as e:
        print(f"hydraulic-vsc: {e}", file=sys.stderr)
        return 130
    except RunFailed as e:
        print(f"hydraulic-vsc: run failed: {e}", file=sys.stderr)
        return 1
    except CosimError as e:
        print(f"hydraulic-vsc: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hydraulic-vsc: interrupted", file=sys.stderr)
        return 130
    return 0


def entry():
    """Console entry point. Exits without interpreter finalization: pythonfmu 0.7's binary has a
    use-after-free in its teardown (its interpreter state is released by a static destructor and then
    again by finalizePythonInterpreter; found with valgrind, see fmu_src/shim/hvsc_shim.c), which made a
    process that had run its FMUs abort with glibc's "corrupted double-linked list" at exit, now and then.
    The project's FMUs built with gcc present carry a shim that calls the finalizer in the right order;
    FMUs built without it, or another tool's pythonfmu FMUs, do not. Everything the command writes is
    written and closed by this point."""
    code = main()
    atexit._run_exitfuncs()   # Python's own exit handlers (the unzipped FMUs' folders go), not the C teardown
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
