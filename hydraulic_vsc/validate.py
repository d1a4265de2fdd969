"""hydraulic-vsc validate: fmpy's checks, fmu-manipulation-toolbox's, and the project's own interface check,
for an FMU or for every FMU of an SSP archive and the system it describes, in one report."""
import shutil
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import re

from .hvsc_spec import BASE_UNITS
from .master import FMU, CoSimulation, CosimError
from .master.cosim import unit_of
from .master.typed import FAMILY, NUMERIC
from .master.unzip import check_archive

# The slots of the paper's loop: the variables an FMU needs to take one, with the units the other side uses.
SLOTS = {"plant": {"input": {"u": "1"}, "output": {"F": "N", "v": "m/s", "p_i": "Pa", "p_o": "Pa"}},
         "controller": {"input": {"F": "N", "F_d": "N", "v": "m/s", "p_i": "Pa", "p_o": "Pa"},
                        "output": {"u": "1"}}}

# the words a slot's variable may go by in another tool's FMU, its name or its description
WORDS = {"u": "valve command cmd input", "F": "force", "v": "velocity speed", "p_i": "pressure inlet in i a",
         "p_o": "pressure outlet out o b", "F_d": "force reference demand desired setpoint"}
DIMENSIONS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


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
            scales = _scales(fmu, slot, {n: fmu.variables[n] for wanted in SLOTS[slot].values() for n in wanted})
            check.notes += [f"fits the {slot} slot"] + units + ([f"scale: {' '.join(scales)}"] if scales else [])
        elif slot_instance:
            check.problems.append(f"does not fit the {slot} slot: no Real {', '.join(missing)}"
                                  " (a name map can rename)" + _renaming(fmu, slot, path, prefix="; "))
    if not fits and not slot_instance:
        hints = [hint for slot in SLOTS for hint in [_renaming(fmu, slot, path)] if hint]
        check.notes.append("fits neither slot of the loop by name (plant: input u, outputs F v p_i p_o; controller: "
                           "inputs F F_d v p_i p_o, output u)" + ("" if hints else
                                                                  "; it can still be connected by a scenario"))
        check.notes += hints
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


def _dimension(fmu, unit):
    """(SI exponents, factor, offset) of an FMU's unit, by its BaseUnit; a missing or '1' unit is
    dimensionless; None when the FMU does not define it."""
    if unit in (None, "", "1"):
        return (0,) * len(DIMENSIONS), 1.0, 0.0
    base = fmu.base_units.get(unit)
    if base is None:
        return None
    return tuple(getattr(base, d) for d in DIMENSIONS), float(base.factor), float(base.offset)


def _slot_dimension(unit):
    exponents = BASE_UNITS.get(unit, {})
    return tuple(exponents.get(d, 0) for d in DIMENSIONS)


def _tokens(var):
    return set(re.split(r"[^a-z0-9]+", f"{var.name} {var.description or ''}".lower())) - {""}


def _renaming(fmu, slot, path, prefix=""):
    """The --map and --scale that make the FMU fit `slot`, as one note, or "": each of the slot's variables
    taken by a Real of the same causality and physical dimension (BaseUnit), the best by its name and
    description where several have it."""
    pairs = []
    for causality, wanted in SLOTS[slot].items():
        for name, unit in wanted.items():
            for var in fmu.md.modelVariables:
                dim = _dimension(fmu, unit_of(var))
                if var.causality == causality and var.type == "Real" and dim and dim[0] == _slot_dimension(unit):
                    score = len(_tokens(var) & set(WORDS.get(name, name).lower().split()) | ({name} & {var.name}))
                    pairs.append((-score, name, var))
    chosen, used = {}, set()
    for _, name, var in sorted(pairs, key=lambda p: p[0]):
        if name not in chosen and var.name not in used:
            chosen[name], used = var, used | {var.name}
    if len(chosen) < sum(len(wanted) for wanted in SLOTS[slot].values()):
        return ""
    maps = [f"--map {slot}.{name}={chosen[name].name}" for wanted in SLOTS[slot].values() for name in wanted
            if chosen[name].name != name]
    options = " ".join(maps + _scales(fmu, slot, chosen))
    return f"{prefix}it fits the {slot} slot renamed and scaled: hydraulic-vsc run --{slot} {path} {options}" \
        if options else ""


def _scales(fmu, slot, chosen):
    """--scale options for the connections into and out of the slot's variables `chosen` {slot name: var}
    whose units differ from the loop's (factor from the FMU's unit definitions)."""
    other = "controller" if slot == "plant" else "plant"
    options = []
    for causality, wanted in SLOTS[slot].items():
        for name, unit in wanted.items():
            var = chosen[name]
            dim = _dimension(fmu, unit_of(var))
            if unit_of(var) in (None, unit) or dim is None or dim[1:] == (1.0, 0.0):
                continue
            factor, offset = dim[1:]
            if causality == "output":   # into the other FMU's input, in the loop's unit
                dest = f"{other}.{name}"
            else:                       # into this FMU's input, from the loop's unit
                dest, factor, offset = f"{slot}.{name}", 1.0 / factor, -offset / factor
            options.append(f"--scale {dest}={factor:.12g}" + (f",{offset:.12g}" if offset else ""))
    return options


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
