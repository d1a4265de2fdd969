"""The command line's grammar: the parser of hydraulic-vsc (one line for a bad argument, exit status 2) and
the options as the keyword arguments of the Python API (hydraulic_vsc.api, sweep)."""
import argparse
import sys

from .master import COUPLINGS, CosimError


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


def solver(args):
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


def system(args):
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


DESCRIPTION = ("Variable-structure (sliding-mode) force control of an electro-hydraulic actuator as FMI "
               "co-simulation FMUs: build them, run and sweep scenarios, check and inspect FMUs. "
               "Exit status: 0 done, 1 a run or check failed, 2 bad input.")


def version():
    """'hydraulic-vsc X.Y.Z (Python ..., fmpy ...)', from the installed distributions' metadata."""
    import platform
    from importlib.metadata import PackageNotFoundError, version as of
    try:
        fmpy = of("fmpy")
    except PackageNotFoundError:
        fmpy = "not installed"
    return f"hydraulic-vsc {of('hydraulic-vsc')} (Python {platform.python_version()}, fmpy {fmpy})"


class _Version(argparse.Action):
    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(version())
        parser.exit()


def parser():
    p = _Parser(prog="hydraulic-vsc", description=DESCRIPTION)
    p.add_argument("--version", action=_Version)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    verbose = [_build(sub), _run(sub)]
    _sweep(sub)
    _plot(sub)
    _report_and_bench(sub)
    x = sub.add_parser("export-ssp", help="write a scenario and its FMUs as an SSP 1.0 archive")
    _system_options(x)
    x.add_argument("--out", default="system.ssp", help="the archive (default: system.ssp)")
    v = sub.add_parser("validate", help="check an FMU or an SSP archive: fmpy, fmu-manipulation-toolbox, the "
                                        "project's interface check (exit status 1 if any problem)")
    v.add_argument("path", help="an .fmu or .ssp file")
    i = sub.add_parser("info", help="print an FMU's interface")
    i.add_argument("fmu", help="path to an .fmu file")
    for s in (*verbose, i):
        s.add_argument("-v", "--verbose", action="store_true", help="show the FMUs' own log messages")
    return p


def _build(sub):
    b = sub.add_parser("build", help="build the project's FMUs (HydraulicActuator, VSCForceController, "
                                     "RigSensor, SignalSource) into build/")
    b.add_argument("--out-dir", default="build", help="folder for the FMUs (default: build)")
    b.add_argument("--fmi3", action="store_true",
                   help="also build their FMI 3.0 editions, OUT_DIR/fmi3/HydraulicActuator3.fmu ... "
                        "SignalSource3.fmu (needs pythonfmu3)")
    return b


def _run(sub):
    r = sub.add_parser("run", help="run a scenario (default: the paper's step test) and write a CSV")
    _system_options(r)
    r.add_argument("--step", type=_number, help="exchange step in s (default: the scenario's, 0.003)")
    r.add_argument("--stop-time", type=_number, help="stop time in s (default: the scenario's)")
    r.add_argument("--coupling", choices=COUPLINGS, help="gauss-seidel (default) or jacobi; see README")
    _solver_options(r, single=True)
    r.add_argument("--out", help="the result file (default: results.csv, or results.parquet with --format parquet)")
    _format_options(r, "the result file: csv (default; streamed as the run goes) or parquet (columnar, "
                       "compressed, written at the end)")
    r.add_argument("--real-time", action="store_true",
                   help="pace the exchanges to the wall clock (hardware-in-the-loop style) and report overruns")
    _isolation_options(r)
    r.add_argument("--metrics", metavar="FILE.json", help="write the step-response metrics (README) as JSON")
    r.add_argument("--plot", metavar="FILE.png", help="draw F, u_c, u_n and u against time")
    return r


def _format_options(p, text):
    from .store import FORMATS, PRECISIONS
    p.add_argument("--format", choices=FORMATS, help=text)   # default: run csv, sweep parquet
    p.add_argument("--precision", choices=PRECISIONS, default="float64",
                   help="the signals' precision in Parquet files (default float64; time stays float64)")


def _sweep(sub):
    w = sub.add_parser("sweep", help="run a grid of settings on all cores; write a table of settings and metrics")
    _system_options(w)
    w.add_argument("--vary", action="append", default=[], type=_axis, metavar="INSTANCE.NAME=A,B,C",
                   help="an axis of the grid (repeatable); also step=..., stop_time=..., coupling=...")
    w.add_argument("--sample", type=_count, metavar="N",
                   help="N draws from the scenario's distributions (normal, uniform) at each grid point")
    w.add_argument("--seed", type=int, default=0, help="the random seed of --sample (default 0)")
    w.add_argument("--dask", metavar="ADDRESS", help="run on a Dask distributed scheduler, e.g. tls://host:8786 "
                                                     "(pip install 'hydraulic-vsc[dask]')")
    w.add_argument("--dask-wait", type=float, default=60.0, metavar="S",
                   help="seconds to wait for the Dask scheduler, then for a first worker (default 60)")
    for option, what in (("--tls-ca-file", "the CA certificate"), ("--tls-cert", "this client's certificate"),
                         ("--tls-key", "this client's private key")):
        w.add_argument(option, metavar="FILE", help=f"tls:// Dask scheduler: {what} (PEM)")
    w.add_argument("--out-dir", default="sweep", help="folder for table.csv and runs/ (default: sweep)")
    w.add_argument("--resume", action="store_true", help="skip the runs OUT_DIR/table.csv already has as done")
    w.add_argument("--overwrite", action="store_true",
                   help="replace an earlier sweep in OUT_DIR (its table.csv and runs/run-*.csv go first)")
    w.add_argument("--step", type=_number, help="exchange step in s of every run (default: the scenario's)")
    w.add_argument("--stop-time", type=_number, help="stop time in s of every run (default: the scenario's)")
    w.add_argument("--workers", type=_count, help="worker processes (default: all cores)")
    w.add_argument("--plot", metavar="FILE.png", help="draw F and sigma against time for every run")
    w.add_argument("--keep", default="row", metavar="row|all|SIGNAL,...",
                   help="what each run keeps besides its table row: row (default: nothing more), all (every "
                        "signal), or the signals named, e.g. plant.F,controller.sigma")
    _format_options(w, "the runs' result files: parquet (default) or csv (every signal, float64)")
    w.add_argument("--reuse", choices=("project", "all", "none"), default="project",
                   help="reset FMU instances between a worker's runs instead of making new ones: the project's "
                        "FMUs (default), all (another tool's FMUs too, if a run after a reset equals a fresh "
                        "run on the sweep's first point), none")
    _isolation_options(w)
    _solver_options(w)


def _plot(sub):
    pl = sub.add_parser("plot", help="draw result files, or a sweep's table, as a PNG")
    pl.add_argument("inputs", nargs="+", help="result files (CSV or Parquet), or a sweep's folder or table")
    pl.add_argument("--out", default="figure.png", help="the PNG (default: figure.png)")
    pl.add_argument("--components", action="store_true", help="draw u_c, u_n and u of one run")
    pl.add_argument("--title", default="", help="a title for the figure")


def _report_and_bench(sub):
    rp = sub.add_parser("report", help="rerun the paper's experiments and write docs/REPRODUCTION.md and figures")
    rp.add_argument("--out", default="docs/REPRODUCTION.md", help="the report (default: docs/REPRODUCTION.md)")
    rp.add_argument("--workers", type=_count, help="worker processes (default: all cores)")
    rp.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")
    bn = sub.add_parser("bench", help="measure a run's cost, where an exchange step's time goes, the plant "
                                       "against a C plant FMU, and integrator designs (about a minute)")
    bn.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")
    bn.add_argument("--runs", type=_count,
                    help="consecutive runs in one process, and runs of a sweep in one worker, to time and weigh "
                         "(default 1000; 10000 for the figure of a night's Monte Carlo study; with --dask, "
                         "the runs of the long sweep, default 10000)")
    bn.add_argument("--dask", action="store_true",
                    help="only the sweep executors: the local pool against 1 and 2 Dask workers on this machine, "
                         "and the client's memory over --runs runs (default here 10,000; a few minutes)")
