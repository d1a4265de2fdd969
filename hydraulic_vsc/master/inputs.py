"""An FMU's inputs from one CSV table, as fmpy's simulate_fmu takes them and the FMI cross-check's
MODEL_in.csv files give them: a time column, then a column per variable, named as in the FMU.

A column naming an input becomes a signal (linear between rows for a continuous Real input, held for a
discrete one or an Integer, Enumeration or Boolean); a column naming a tunable parameter becomes events,
one at each row where its value changes. A time given twice is a jump: the later row holds from then on.
"""
from pathlib import Path

from .errors import CosimError
from .typed import NUMERIC, check_number, family, parse_value
from ..hvsc_spec.signals import read_table, sampler


def table_inputs(fmu, instance, path, folder="."):
    """({"instance.input": function of t}, [(time, {"instance.parameter": value})]) of the table `path`
    (relative to `folder`) for the FMU `fmu`; CosimError naming a column the FMU cannot take."""
    path = Path(folder) / path
    try:
        header, times, columns = read_table(path)
    except ValueError as e:
        raise CosimError(f"inputs of {instance}: {e}") from None
    signals, events = {}, []
    for name, column in zip(header[1:], columns):
        var = fmu.variables.get(name)
        where = f"inputs of {instance}: {path.name}, column {name}"
        if var is None or not (var.causality == "input" or var.variability == "tunable"):
            raise CosimError(f"{where}: {instance} has no input or tunable parameter of that name")
        if family(var) not in NUMERIC:
            raise CosimError(f"{where}: a {var.type} variable takes no table")
        if var.causality == "input":
            if family(var) != "Real":
                try:
                    for value in column:
                        check_number(value, var)
                except ValueError as e:
                    raise CosimError(f"{where}: {name} {e}") from None
            continuous = family(var) == "Real" and var.variability == "continuous"
            signals[f"{instance}.{name}"] = sampler(times, column, continuous)
            continue
        previous = None
        for t, value in zip(times, column):
            if value != previous:
                try:
                    events.append((float(t), {f"{instance}.{name}": parse_value(float(value), var)}))
                except ValueError as e:
                    raise CosimError(f"{where}: {e}") from None
                previous = value
    return signals, events
