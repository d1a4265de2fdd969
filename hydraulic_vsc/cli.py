"""hydraulic-vsc: build the FMUs, run scenarios, inspect FMUs. A thin layer over hydraulic_vsc.api.

Exit status: 0 done, 1 the run failed part-way (the rows computed so far are written), 2 bad input.
"""
import argparse
import os
import sys
import time

from . import api, build as builder
from .master import COUPLINGS, FMU, CosimError, RunFailed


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


def parser():
    p = _Parser(prog="hydraulic-vsc", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build", help="build build/HydraulicActuator.fmu and build/VSCForceController.fmu")
    b.add_argument("--out-dir", default="build", help="folder for the FMUs (default: build)")

    r = sub.add_parser("run", help="run a scenario (default: the paper's step test) and write a CSV")
    r.add_argument("scenario", nargs="?", help="a scenario JSON file or a shipped scenario name (default: baseline)")
    r.add_argument("--plant", help="an FMI 2.0 co-simulation FMU to use as the plant")
    r.add_argument("--controller", help="an FMI 2.0 co-simulation FMU to use as the controller")
    r.add_argument("--set", action="append", default=[], type=_assignment, metavar="INSTANCE.NAME=VALUE",
                   help="set a parameter of an FMU by its FMI name, e.g. plant.beta=7e8 (repeatable)")
    r.add_argument("--step", type=_number, help="exchange step in s (default: the scenario's, 0.003)")
    r.add_argument("--stop-time", type=_number, help="stop time in s (default: the scenario's)")
    r.add_argument("--coupling", choices=COUPLINGS, help="gauss-seidel (default) or jacobi; see README")
    r.add_argument("--out", default="results.csv", help="result CSV (default: results.csv)")
    r.add_argument("--build-dir", default="build", help="where the project's FMUs are built (default: build)")

    i = sub.add_parser("info", help="print an FMU's interface")
    i.add_argument("fmu", help="path to an .fmu file")

    for s in (b, r, i):
        s.add_argument("-v", "--verbose", action="store_true", help="show the FMUs' own log messages")
    return p


def cmd_build(args):
    for path, _ in builder.ensure_built(args.out_dir, force=True).values():
        print(f"built {path}")


def cmd_run(args):
    swap = {k: v for k, v in (("plant", args.plant), ("controller", args.controller)) if v}
    started = time.perf_counter()
    try:
        results = api.run(args.scenario, set=dict(args.set), swap=swap, step=args.step, stop_time=args.stop_time,
                          coupling=args.coupling, build_dir=args.build_dir, verbose=args.verbose)
    except RunFailed as e:
        if len(e.results.time):
            api.write_csv(e.results, args.out)
            print(f"hydraulic-vsc: {len(e.results.time)} rows up to t = {e.results.time[-1]:.6g} s "
                  f"written to {args.out} (incomplete)", file=sys.stderr)
        raise
    elapsed = time.perf_counter() - started
    api.write_csv(results, args.out)
    print(summary(results, args, elapsed))


def summary(results, args, elapsed):
    t = results.time
    lines = [f"{len(t)} exchange points, t = {t[0]:g} .. {t[-1]:g} s, step {t[1] - t[0]:g} s; "
             f"{elapsed:.2f} s wall ({(t[-1] - t[0]) / elapsed:.1f}x real time); results in {args.out}",
             f"{'signal':<22}{'initial':>14}{'final':>14}{'min':>14}{'max':>14}"]
    for name, y in results.columns.items():
        lines.append(f"{name:<22}{y[0]:>14.6g}{y[-1]:>14.6g}{y.min():>14.6g}{y.max():>14.6g}")
    return "\n".join(lines)


def cmd_info(args):
    fmu = FMU(args.fmu, "fmu")
    md = fmu.md
    print(f"{md.modelName} (FMI {md.fmiVersion} co-simulation, {md.generationTool})")
    if md.description:
        print(md.description)
    for causality in ("input", "output", "parameter"):
        names = fmu.names(causality)
        if not names:
            continue
        print(f"\n{causality}s:")
        for name in names:
            v = fmu.variables[name]
            rng = f"[{v.min if v.min is not None else ''}, {v.max if v.max is not None else ''}]" \
                if v.min is not None or v.max is not None else ""
            print(f"  {name:<16}{v.type:<8}{v.unit or '':<8}{'' if v.start is None else v.start:<22}{rng:<18}"
                  f"{v.description or ''}")


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        {"build": cmd_build, "run": cmd_run, "info": cmd_info}[args.command](args)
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
    """Console entry point. Exits without interpreter finalization, where a process that had run
    pythonfmu FMUs aborted with glibc's "corrupted double-linked list" in 10 of 12 runs of one FMU
    build. The cause was not found: those runs raised no exception, so it is not pythonfmu's double
    release after a Fatal (guarded in hvsc_fmi), and it has not been reproduced since. Everything the
    command writes is written and closed by this point."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
