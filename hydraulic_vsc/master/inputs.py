"""An FMU's inputs from one CSV table, as fmpy's simulate_fmu takes them and the FMI cross-check's
MODEL_in.csv files give them: a time column, then a column per variable, named as in the FMU.

A column naming an input becomes a signal (linear between rows for a continuous Real input, held for a
discrete one or an Integer, Enumeration or Boolean); a column naming a tunable parameter becomes events,
one at each row where its value changes. A time given twice is a jump: the later row holds from then on.
Whole-number cells are read as integers, so a 64-bit value arrives exactly. An FMI 3.0 array's column holds
its elements in each cell, space-separated in row-major order ("1 2"), as the cross-check's files and fmusim
have them; a column may also name one element (`y[2]`).
"""
import math
from pathlib import Path

from .errors import CosimError
from .typed import NUMERIC, check_number, elements, family, parse_value
from ..hvsc_spec.signals import WHOLE, read_cells, sampler


def table_inputs(fmu, instance, path, folder="."):
    """({"instance.input": function of t}, [(time, {"instance.parameter": value})]) of the table `path`
    (relative to `folder`) for the FMU `fmu`; CosimError naming a column the FMU cannot take."""
    path = Path(folder) / path
    try:
        header, times, cells = read_cells(path)
    except ValueError as e:
        raise CosimError(f"inputs of {instance}: {e}") from None
    signals, events = {}, []
    for name, column in zip(header[1:], cells):
        var = fmu.variables.get(name)
        where = f"inputs of {instance}: {path.name}, column {name}"
        if var is not None and var.type in ("String", "Binary"):
            raise CosimError(f"{where}: {name} is a {var.type}; String and Binary variables take no table "
                             f"(a parameter of either is set with --set)")
        if var is None or not (var.causality == "input" or var.variability == "tunable"):
            raise CosimError(f"{where}: {instance} has no input or tunable parameter of that name")
        if family(var) == "Array":
            parts = _split(column, len(elements(var)), where)
            columns = [(e, [p[k] for p in parts]) for k, e in enumerate(elements(var, name))]
        elif family(var) in NUMERIC:
            columns = [(var, column)]
        else:
            raise CosimError(f"{where}: a {var.type} variable takes no table")
        for element, texts in columns:
            try:
                values = _numbers(texts, element)
            except ValueError as e:
                raise CosimError(f"{where}: {e}") from None
            target = f"{instance}.{element.name if element is not var else name}"
            if var.causality == "input":
                signals[target] = _signal(element, times, values, where)
            else:
                events += _events(element, target, times, values, where,
                                  fmu.strict.get(name) if element is var else None)
    return signals, events


def _split(column, size, where):
    """Each cell of an array's column as its `size` element texts."""
    parts = [cell.split() for cell in column]
    for row, part in enumerate(parts, 1):
        if len(part) != size:
            raise CosimError(f"{where}: row {row} has {len(part)} values, the array {size} elements "
                             f"(space-separated in one cell, row-major)")
    return parts


def _numbers(texts, var):
    """The cells as numbers of the variable's family: whole numbers as Python ints (exact at any size)."""
    if family(var) == "Real":
        values = [float(t) for t in texts]
    else:
        values = [_whole(t) for t in texts]
    for row, value in enumerate(values, 1):
        if not math.isfinite(value):
            raise ValueError(f"row {row}: its values must be finite numbers (got {texts[row - 1].strip()})")
    return values


def _whole(text):
    """A cell of a whole-number variable: an int, exact, where it is written as one; a decimal that is whole
    and within 2**53 (where float64 is exact) as an int too; any other decimal as the float it is, for the
    range and type checks to name."""
    text = text.strip()
    if WHOLE.match(text):
        return int(text)
    value = float(text)
    if value.is_integer() and abs(value) > 2**53:
        raise ValueError(f"{text} is a whole number beyond 2**53 written as a decimal, which float64 does not "
                         f"hold exactly: write its digits")
    return int(value) if value.is_integer() else value


def _signal(var, times, values, where):
    if family(var) != "Real":
        try:
            for value in values:
                check_number(value, var)
        except ValueError as e:
            raise CosimError(f"{where}: {var.name} {e}") from None
    return sampler(times, values, family(var) == "Real" and var.variability == "continuous")


def _events(var, target, times, values, where, above=None):
    """[(time, {target: value})] at the table's first row and each row where the value changes; `above`: the
    variable's exclusive lower bound (FMU.strict)."""
    events, previous = [], None
    for t, value in zip(times, values):
        if value != previous:
            try:
                events.append((float(t), {target: parse_value(value, var, above)}))
            except ValueError as e:
                raise CosimError(f"{where}: {e}") from None
            previous = value
    return events
