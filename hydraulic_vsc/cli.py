"""hydraulic-vsc: build the FMUs, run scenarios, inspect FMUs. A thin layer over hydraulic_vsc.api.

Exit status: 0 done, 1 the run failed part-way (the rows computed so far are written) or a check found
problems, 2 bad input, 130 interrupted, 141 stdout's reader went away (SIGPIPE's status).
"""
import atexit
import json
import os
import signal
import sys
import time
import warnings
from pathlib import Path

# only what `run` needs: sweep, plots (matplotlib), report (scipy), ssp come with their commands
from . import api, build as builder, store
from .analysis import metrics, targets
from .cli_args import parser, solver, system
from .files import atomic_open, check_output_file, check_output_folder
from .master import CosimError, Interrupted, RunFailed, request_stop
from .scenario import BASELINE


def cmd_build(args):
    from .progress import Progress
    bar = Progress("FMU", desc="building", terminal_only=True)
    editions = [(2, builder.FMUS)] + ([(3, builder.FMUS3)] if args.fmi3 else [])
    for fmi, models in editions:
        for path, _ in builder.ensure_built(args.out_dir, models, force=True, progress=bar, fmi=fmi).values():
            kernel = builder.kernel_of(path)
            print(f"built {path}" + (f" (plant kernel: {kernel})" if kernel else ""))


def build_first(scenario, args):
    """Build the project's FMUs the scenario needs and lacks (the first run in a checkout), saying so, with
    a progress bar on a terminal, so that the run's own time is the run's."""
    from .progress import Progress
    missing = builder.stale(args.build_dir, api.project_models(scenario, system(args)["swap"]))
    if missing:
        print(f"hydraulic-vsc: building {', '.join(missing)} into {args.build_dir} (once, until their sources "
              f"change)", file=sys.stderr, flush=True)
        bar = Progress("FMU", desc="building", terminal_only=True)
        builder.ensure_built(args.build_dir, missing, progress=bar)


def cmd_run(args):
    if args.input and not args.fmu:
        raise CosimError("--input is the table of the FMU given with --fmu")
    if args.fmu and args.scenario:
        raise CosimError(f"give a scenario or --fmu, not both (got {args.scenario} and --fmu {args.fmu})")
    parquet = run_format(args)
    if not args.fmu:
        build_first(api.load_scenario(args.scenario), args)
    started = time.perf_counter()
    try:
        results = api.run(api.fmu_scenario(args.fmu, args.input) if args.fmu else args.scenario, **system(args),
                          step=args.step, stop_time=args.stop_time, coupling=args.coupling, verbose=args.verbose,
                          real_time=args.real_time, stream_to=None if parquet else args.out, isolate=args.isolate,
                          timeout=args.timeout, **solver(args))
    except RunFailed as e:
        if parquet and len(e.results.time):
            store.write_run(e.results, args.out, args.precision)
        if len(e.results.time):
            print(f"hydraulic-vsc: {len(e.results.time)} rows up to t = {e.results.time[-1]:.6g} s "
                  f"written to {args.out} (incomplete)", file=sys.stderr)
        raise
    if parquet:
        store.write_run(results, args.out, args.precision)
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
        from .analysis import plots
        plots.components(results, args.plot, title=args.scenario or BASELINE)
    print(summary(results, args, elapsed, values))


def run_format(args):
    """True for Parquet results (--format parquet, or an --out ending .parquet); sets run's default --out."""
    parquet = args.format == "parquet" or (args.format is None and str(args.out or "").endswith(store.SUFFIX))
    named = Path(args.out).suffix.lower() if args.out else ""
    if args.format and named in (".csv", store.SUFFIX) and (named == store.SUFFIX) != parquet:
        raise CosimError(f"--out {args.out} names a {'Parquet' if named == store.SUFFIX else 'CSV'} file, --format "
                         f"{args.format} the other: give one of them")
    args.out = args.out or ("results.parquet" if parquet else "results.csv")
    if args.precision != "float64" and not parquet:
        raise CosimError("--precision applies to Parquet results: add --format parquet")
    return parquet


def summary(results, args, elapsed, values):
    t = results.time
    lines = [f"{len(t)} exchange points, t = {t[0]:g} .. {t[-1]:g} s, step {t[1] - t[0]:g} s; "
             f"{elapsed:.2f} s wall ({(t[-1] - t[0]) / elapsed:.1f}x real time); results in {args.out}",
             f"{'signal':<22}{'initial':>14}{'final':>14}{'min':>14}{'max':>14}"]
    for name, y in results.columns.items():
        lines.append(f"{name:<22}{y[0]:>14.6g}{y[-1]:>14.6g}{y.min():>14.6g}{y.max():>14.6g}")
    lines += [f"algebraic loop {loop}: solved at every exchange, in at most {passes} pass(es)"
              for loop, passes in results.loops]
    if results.stopped:
        lines.append(f"{results.stop_note()}: the FMU asked to end the simulation there; every row up to it is kept")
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


def _progress():
    """A progress bar for runs (progress.Progress), naming the last run that did not end ok."""
    from .progress import Progress
    bar = Progress("run", terminal_only=True)
    return lambda done, total, row: bar(done, total, f"run {row['run']} {row['status']}"
                                        if row["status"] != "ok" else "")


def dask_client(args):
    from .sweep import remote
    security = None
    if args.tls_ca_file or args.tls_cert or args.tls_key:
        from distributed.security import Security
        security = Security(tls_ca_file=args.tls_ca_file, tls_client_cert=args.tls_cert,
                            tls_client_key=args.tls_key, require_encryption=True)
    return remote.connect(args.dask, timeout=args.dask_wait, wait=args.dask_wait, security=security,
                          warn=lambda text: print(text, file=sys.stderr))


def cmd_sweep(args):
    from . import sweep
    from .analysis import sweep_summary
    scenario = experiment(args)
    keep = store.Keep(args.keep, args.format or "parquet", args.precision)
    if args.plot:
        keep = keep.with_signals(sweep.PLOT_SIGNALS)
    if not keep.files and args.precision != "float64":
        raise CosimError("--precision applies to kept signals, and the sweep keeps the table row only: add --keep")
    cleared = earlier_sweep(args.out_dir, args.resume, args.overwrite)
    build_first(scenario, args)
    client = dask_client(args) if args.dask else None
    bar, ran = _progress(), [0]   # ran: the runs this sweep made (--resume keeps the others)

    def progress(done, total, row):
        ran[0] += 1
        bar(done, total, row)
    try:
        rows, table = sweep.run(scenario, vary=dict(args.vary), **system(args), sample=args.sample or 0,
                                seed=args.seed, out_dir=args.out_dir, workers=args.workers, progress=progress,
                                dask=client, resume=args.resume, keep_rows=False,
                                isolate=args.isolate, timeout=args.timeout, reuse=args.reuse, keep=keep,
                                say=lambda text: print(f"hydraulic-vsc: {text}", file=sys.stderr), **solver(args))
    finally:
        if client:
            client.close()
    counts, lines = sweep_summary.of_table(table)
    total = sum(counts.values())
    failed = sum(n for status, n in counts.items() if not sweep.succeeded(status))
    for r in rows:
        print(f"hydraulic-vsc: run {r['run']} {r['status']}: {r['error']}", file=sys.stderr)
    if failed > len(rows):
        print(f"hydraulic-vsc: and {failed - len(rows)} more runs not ok (their rows are in {table})", file=sys.stderr)
    if cleared:
        print(f"removed the earlier sweep in {args.out_dir} ({cleared})")
    if args.resume:
        lines.insert(0, f"resumed: ran {ran[0]}, kept {total - ran[0]} done before")
    print("\n".join(lines))
    print(f"table in {table}")
    if args.plot:
        print(f"wrote {sweep.plot(table, args.plot, title=args.scenario or BASELINE)}")
    if failed:
        raise RunFailed(f"{failed} of {total} runs failed (see {table})", None)


def experiment(args):
    """The sweep's scenario with --stop-time and --step over its own: settings of every run, not axes of the
    grid (which would label every run of a plot with them)."""
    import dataclasses
    given = {k: v for k, v in (("stop_time", args.stop_time), ("step", args.step)) if v is not None}
    sc = api.load_scenario(args.scenario)
    axes = {k for k, _ in args.vary} | {k for p in (sc.sweep if isinstance(sc.sweep, list) else [sc.sweep]) for k in p}
    both = sorted(set(given) & axes)
    if both:
        raise CosimError(f"--{both[0].replace('_', '-')} and a sweep axis {both[0]}: give one of them")
    return dataclasses.replace(sc, **given) if given else sc


def earlier_sweep(out_dir, resume, overwrite):
    """Refuse a folder that holds another sweep's table or runs, which a new sweep would mix with its own,
    unless --resume (go on with it) or --overwrite (its table and run files go first; returned as text)."""
    from .sweep import COLUMNAR, RUNS, TABLE
    out_dir = Path(out_dir)
    runs = sorted(p for p in (out_dir / RUNS).glob("run-*") if p.suffix in (".csv", store.SUFFIX)) \
        if (out_dir / RUNS).is_dir() else []
    tables = [out_dir / name for name in (TABLE, COLUMNAR) if (out_dir / name).exists()]
    if resume and overwrite:
        raise CosimError("--resume goes on with the sweep in --out-dir, --overwrite replaces it: give one")
    if resume or not (runs or tables):
        return ""
    what = ", ".join([t.name for t in tables] + ([f"{len(runs)} run files"] if runs else []))
    if not overwrite:
        raise CosimError(f"--out-dir {out_dir} holds an earlier sweep ({what}): give --resume to go on with it, "
                         f"--overwrite to replace it, or another --out-dir")
    for path in [*runs, *tables]:
        path.unlink(missing_ok=True)
    return what


def cmd_plot(args):
    from . import sweep
    from .analysis import plots
    inputs = [Path(p) for p in args.inputs]
    if len(inputs) == 1 and (inputs[0].is_dir() or inputs[0].name in (sweep.TABLE, sweep.COLUMNAR)):
        table = inputs[0] / sweep.TABLE if inputs[0].is_dir() else inputs[0]
        print(f"wrote {sweep.plot(table, args.out, args.title)}")
        return
    runs = [(p.stem, store.read_results(p)) for p in inputs]
    if args.components:
        if len(runs) != 1:
            raise CosimError("--components draws one run: give one result file")
        path = plots.components(runs[0][1], args.out, args.title)
    else:
        path = plots.responses(runs, args.out, args.title)
    print(f"wrote {path}")


def cmd_bench(args):
    if args.dask:
        from .sweep import benchmark
        for line in benchmark.lines(args.build_dir, long_runs=args.runs or 10_000):
            print(line, flush=True)
        return
    from . import bench
    runs = args.runs or 1000
    if runs < 10:
        raise CosimError(f"--runs must be at least 10 (got {runs})")
    from .progress import Progress
    print("\n".join(bench.run(args.build_dir, runs, progress=Progress("stage", desc="bench", terminal_only=True))))


def cmd_export_ssp(args):
    path = api.export_ssp(args.scenario, args.out, **system(args))
    print(f"wrote {path}")


def cmd_validate(args):
    from . import validate
    text, problems = validate.render(validate.validate(args.path))
    print(text)
    print(f"{problems} problem(s)" if problems else "no problems")
    return 1 if problems else 0   # the report says what; nothing ran, so no "run failed"


def cmd_report(args):
    from .analysis import report   # here, not at the top: it pulls in scipy.optimize, which no other command needs
    path = report.write(args.out, workers=args.workers, build_dir=args.build_dir, progress=_progress())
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


COMMANDS = {"build": cmd_build, "run": cmd_run, "sweep": cmd_sweep, "plot": cmd_plot, "report": cmd_report,
            "export-ssp": cmd_export_ssp, "validate": cmd_validate, "bench": cmd_bench, "info": cmd_info}


def check_outputs(args):
    """Every path a command will write, checked before anything runs (or builds): the option names are the
    same in every command. A build folder only has to be a folder: its FMUs may all be there, fresh."""
    for key in ("out", "metrics", "plot"):
        if getattr(args, key, None):
            check_output_file(getattr(args, key), f"--{key}")
    if getattr(args, "out_dir", None):
        check_output_folder(args.out_dir, "--out-dir")
    if getattr(args, "build_dir", None):
        check_output_folder(args.build_dir, "--build-dir", probe=False)


def _warning(message, category, filename, lineno, file=None, line=None):
    """A warning as one line of the tool's, without the source line Python would show."""
    print(f"hydraulic-vsc: warning: {message}", file=sys.stderr)


def main(argv=None):
    args = parser().parse_args(argv)
    warnings.showwarning = _warning
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, _stop)
    try:
        if args.command == "run":
            run_format(args)   # the default --out, checked with the others
        check_outputs(args)
        return COMMANDS[args.command](args) or 0   # a command returns its exit status, or None for 0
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


def entry():
    """Console entry point. Exits without interpreter finalization: pythonfmu 0.7's binary has a
    use-after-free in its teardown (its interpreter state is released by a static destructor and then
    again by finalizePythonInterpreter; found with valgrind, see fmu_src/shim/hvsc_shim.c), which made a
    process that had run its FMUs abort with glibc's "corrupted double-linked list" at exit, now and then.
    The project's FMUs built with gcc present carry a shim that calls the finalizer in the right order;
    FMUs built without it, or another tool's pythonfmu FMUs, do not. Everything the command writes is
    written and closed by this point."""
    try:
        try:
            code = main()
        except SystemExit as e:   # argparse's --help and errors: their output is flushed below too
            code = e.code if isinstance(e.code, int) else 0 if e.code is None else 1
        sys.stdout.flush()
    except BrokenPipeError:
        code = broken_pipe()
    atexit._run_exitfuncs()   # Python's own exit handlers (the unzipped FMUs' folders go), not the C teardown
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:
            quiet(stream)
    os._exit(code)


SIGPIPE_STATUS = 128 + 13   # what the shell reports for a writer killed by SIGPIPE (`yes | head`), as git gives


def broken_pipe():
    """The reader of stdout went away (`hydraulic-vsc info X.fmu | head -3`): end quietly, as Unix tools do,
    with the shell's status for SIGPIPE, 141, so that `set -o pipefail` still tells that the output was cut.
    Whatever the command wrote to files is complete: the pipe breaks only when stdout is written to."""
    quiet(sys.stdout)
    return SIGPIPE_STATUS


def quiet(stream):
    """Send what is left of `stream` (and anything written to it later) to /dev/null: Python would otherwise
    fail again flushing it."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, stream.fileno())
    os.close(devnull)


if __name__ == "__main__":
    entry()
