"""hydraulic-vsc validate: fmpy's checks, fmu-manipulation-toolbox's, and the project's own interface check,
for an FMU or for every FMU of an SSP archive and the system it describes, in one report."""
import shutil
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from .master import FMU, CoSimulation, CosimError
from .master.cosim import unit_of
from .master.typed import FAMILY, NUMERIC
from .master.unzip import check_archive

# The slots of the paper's loop: the variables an FMU needs to take one, with the units the other side uses.
SLOTS = {"plant": {"input": {"u": "1"}, "output": {"F": "N", "v": "m/s", "p_i": "Pa", "p_o": "Pa"}},
         "controller": {"input": {"F": "N", "F_d": "N", "v": "m/s", "p_i": "Pa", "p_o": "Pa"},
                        "output": {"u": "1"}}}


@dataclass
class Check:
    title: str
    problems: list = field(default_factory=list)
    notes: list = field(default_factory=list)


def archive_check(path):
    check = Check("archive (every member against its CRC)")
    try:
        check_archive(path, "SSP archive" if Path(path).suffix.lower() == ".ssp" else "FMU")
    except CosimError as e:
        check.problems.append(str(e))
    return check


def fmpy_check(path):
    from fmpy.validation import validate_fmu
    try:
        return Check("fmpy validate", [" ".join(str(p).split()) for p in validate_fmu(str(path))])
    except Exception as e:   # fmpy raises plain Exceptions for unreadable archives
        return Check("fmpy validate", [f"cannot validate: {e}"])


def fmutool_check(path):
    fmutool = shutil.which("fmutool") or str(Path(sys.executable).with_name("fmutool"))
    if not Path(fmutool).exists():
        return Check("fmu-manipulation-toolbox", notes=["not installed (pip install fmu-manipulation-toolbox)"])
    done = subprocess.run([fmutool, "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    lines = [" ".join(line.split("|", 1)[-1].split()) for line in (done.stdout + done.stderr).splitlines()]
    problems = [line for line in lines if "ERROR" in line or "WARNING" in line]
    if done.returncode != 0 and not problems:
        problems = [f"fmutool exited with status {done.returncode}"]
    ok = any("compliant with FMI-2.0" in line for line in lines) and any("No semantic error" in line for line in lines)
    if not ok and not problems:
        problems = ["fmutool did not report the FMU compliant"]
    return Check("fmu-manipulation-toolbox", problems)


def interface_check(path, instance=None, names=None):
    """Does the FMU load as FMI 2.0 co-simulation, and which slot of the loop does it fit?"""
    check = Check("interface" + (f" ({instance})" if instance else ""))
    try:
        fmu = FMU(path, instance or "fmu", names=names)
    except CosimError as e:
        check.problems.append(str(e))
        return check
    feeds = fmu.feedthrough()
    slot_instance = instance in SLOTS   # a component named plant or controller must fit that slot
    slots = [instance] if slot_instance else list(SLOTS)
    fits = []
    for slot in slots:
        missing, units = [], []
        for causality, wanted in SLOTS[slot].items():
            for name, unit in wanted.items():
                var = fmu.variables.get(name)
                if var is None or var.causality != causality or var.type != "Real":
                    missing.append(f"{causality} {name}")
                elif unit_of(var) not in (None, unit):
                    units.append(f"{name} is in {unit_of(var)}, the loop uses {unit}: scale its connection")
        if not missing:
            fits.append(slot)
            check.notes += [f"fits the {slot} slot"] + units
        elif slot_instance:
            check.problems.append(f"does not fit the {slot} slot: no Real {', '.join(missing)}"
                                  " (a name map can rename)")
    if not fits and not slot_instance:
        check.notes.append("fits neither slot of the loop (plant: input u, outputs F v p_i p_o; controller: "
                           "inputs F F_d v p_i p_o, output u); it can still be connected by a scenario")
    direct = sorted(name for name, deps in feeds.items() if deps)
    check.notes.append("outputs depending directly on inputs: " + (", ".join(direct) if direct else "none"))
    silent = sorted(fmu.silent_outputs())
    if silent and fmu.names("input"):
        check.notes.append(f"outputs declaring no dependencies, so depending on every input (FMI 2.0): "
                           f"{', '.join(silent)}; if they do not, state it: --feedthrough {instance or 'INSTANCE'}=none")
    kinds = Counter(v.type for v in fmu.md.modelVariables if v.causality in ("input", "output", "parameter"))
    check.notes.append("variables by type: " + ", ".join(f"{n} {kind}" for kind, n in sorted(kinds.items())) +
                       "".join(f"; {kind} variables are not recorded or connected" for kind in sorted(kinds)
                               if FAMILY.get(kind) not in NUMERIC))
    return check


def describe(path):
    """hydraulic-vsc info: the FMU's interface as text, under column headers, every variable with its type,
    unit, variability (which parameters are tunable), start, range (an Enumeration's items) and description."""
    check_archive(path, "FMU")   # first, so that a damaged archive is named as such, without an instance
    fmu = FMU(path, "fmu")
    md = fmu.md
    lines = [f"{md.modelName} (FMI {md.fmiVersion} co-simulation, {md.generationTool})"] + \
        ([md.description] if md.description else [])
    row = "  {:<16}{:<12}{:<8}{:<12}{:<22}{:<17} {}"
    for causality in ("input", "output", "parameter"):
        names = fmu.names(causality)
        if names:
            lines += [f"\n{causality}s:", row.format("name", "type", "unit", "variability", "start", "range",
                                                     "description").rstrip()]
        for name in names:
            v = fmu.variables[name]
            low = f"({fmu.strict[name]}" if name in fmu.strict else f"[{'' if v.min is None else v.min}"   # ( exclusive
            rng = f"{low}, {'' if v.max is None else v.max}]" if low != "[" or v.max is not None else ""
            items = getattr(v.declaredType, "items", None) if v.type == "Enumeration" else None
            rng = "{" + ", ".join(f"{i.name}={i.value}" for i in items) + "}" if items else rng
            lines.append(row.format(name, v.type, v.unit or "", v.variability or "",
                                    "" if v.start is None else v.start, rng, v.description or "").rstrip())
    if any(fmu.variables[n].variability == "tunable" for n in fmu.names("parameter")):
        lines.append("\ntunable parameters may change during a run (an event, an input table's column); fixed ones "
                     "are set before it")
    return "\n".join(lines)


def validate(path):
    """[(subject, [Check])] for an .fmu or an .ssp file."""
    path = Path(path)
    if path.is_dir():
        raise CosimError(f"{path} is a folder, not an FMU or SSP file (both are zip archives)")
    if not path.is_file():
        raise CosimError(f"not found: {path}")
    archive = archive_check(path)
    if archive.problems:   # the other checks would read a damaged archive and say misleading things
        return [(path.name, [archive])]
    if path.suffix.lower() != ".ssp":
        return [(path.name, [archive, fmpy_check(path), fmutool_check(path), interface_check(path)])]
    from . import ssp
    sc = ssp.load(path)
    report = []
    for instance, fmu in sc.fmus.items():
        report.append((f"{path.name}: {instance} ({Path(fmu).name})",
                       [fmpy_check(fmu), fmutool_check(fmu), interface_check(fmu, instance, sc.names.get(instance))]))
    system = Check("connections and parameters")
    try:
        cosim = CoSimulation(sc.fmus, sc.connections, sc.signals, sc.parameters, folder=sc.folder, names=sc.names)
        system.notes.append("gauss-seidel order: " + " -> ".join(cosim.feedthrough_order()))
        system.notes += [f"algebraic loop {loop}: iterated at every exchange" for loop in cosim.loops()]
    except CosimError as e:
        system.problems.append(str(e))
    report.append((f"{path.name}: the system", [system]))
    return report


def render(report):
    """The report as text, and the number of problems."""
    lines, count = [], 0
    for subject, checks in report:
        lines.append(subject)
        for c in checks:
            count += len(c.problems)
            lines.append(f"  {c.title}: " + ("ok" if not c.problems else f"{len(c.problems)} problem(s)"))
            lines += [f"    - {p}" for p in c.problems] + [f"    {n}" for n in c.notes]
    return "\n".join(lines), count
