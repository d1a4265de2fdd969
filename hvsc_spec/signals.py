"""Signal sources: the master samples them at every exchange point and sets them into FMU inputs, and the
SignalSource FMU carries one into systems for other masters (SSP).

A signal is given as data, e.g. {"type": "step", "time": 5, "initial": 0, "final": 1000}:
    constant  value
    step      time, initial, final                  (final from t >= time on)
    ramp      start_time, duration, initial, final  (linear in between)
    sine      amplitude, frequency [Hz], offset, phase [rad], start_time (offset before start_time)
    table     file (CSV with header time,value; a time given twice is a jump, the later row holding from
              then on), interpolation linear | hold, relative to the scenario's folder; held constant
              outside its time range
"""
import csv
import math
import re
from bisect import bisect_right
from pathlib import Path

import numpy as np

KINDS = ("constant", "step", "ramp", "sine", "table")
# the SignalSource FMU's `type` codes (a table signal has none: it needs its file)
CODES = {1: "constant", 2: "step", 3: "ramp", 4: "sine"}
KEYS = {   # kind -> {key: default, None if required}
    "constant": {"value": None},
    "step": {"time": None, "initial": 0.0, "final": None},
    "ramp": {"start_time": None, "duration": None, "initial": 0.0, "final": None},
    "sine": {"amplitude": None, "frequency": None, "offset": 0.0, "phase": 0.0, "start_time": 0.0},
    "table": {"file": None, "interpolation": "linear"},
}


def make_signal(spec, name, folder=Path(".")):
    """A function t -> value from a signal spec; ValueError names `name` and what is wrong."""
    if not isinstance(spec, dict) or not isinstance(spec.get("type"), str) or spec["type"] not in KEYS:
        raise ValueError(f"signal {name}: needs a 'type' of {', '.join(KEYS)} (got {spec!r})")
    kind = spec["type"]
    unknown = set(spec) - set(KEYS[kind]) - {"type"}
    if unknown:
        raise ValueError(f"signal {name}: unknown key(s) {', '.join(sorted(unknown))} for a {kind}")
    a = {}
    for key, default in KEYS[kind].items():
        value = spec.get(key, default)
        if value is None:
            raise ValueError(f"signal {name}: a {kind} needs '{key}'")
        if key in ("file", "interpolation"):
            if not isinstance(value, str):
                raise ValueError(f"signal {name}: '{key}' must be a string (got {value!r})")
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"signal {name}: '{key}' must be a finite number (got {value!r})")
            # a whole value stays an int: an Integer input (FMI 3.0's 64-bit ones too) gets it exactly
            value = value if isinstance(value, int) and key in ("value", "initial", "final") else float(value)
        a[key] = value
    if kind == "constant":
        return lambda t: a["value"]
    if kind == "step":
        return lambda t: a["final"] if t >= a["time"] else a["initial"]
    if kind == "ramp":
        if a["duration"] <= 0:
            raise ValueError(f"signal {name}: 'duration' must be > 0")
        t0, d, y0, y1 = a["start_time"], a["duration"], a["initial"], a["final"]
        return lambda t: y0 + (y1 - y0) * min(max((t - t0) / d, 0.0), 1.0)
    if kind == "sine":
        A, f, off, ph, t0 = a["amplitude"], a["frequency"], a["offset"], a["phase"], a["start_time"]
        return lambda t: off + A * math.sin(2 * math.pi * f * (t - t0) + ph) if t >= t0 else off
    return _table(a, name, Path(folder))


def read_table(path):
    """(column names, times, [values of each column]) of a CSV table whose first column is time: a header
    row, then numbers; '#' lines are comments. Times may repeat (a jump: the value just before it, then the
    value from then on, as the FMI cross-check's _in.csv files write it) but never decrease. A column of
    whole numbers written as such is a list of Python ints (exact, e.g. 64-bit integers beyond 2**53), any
    other a float64 array (numbers). ValueError saying what is wrong."""
    header, times, cells = read_cells(path)
    try:
        return header, times, [numbers(column) for column in cells]
    except ValueError as e:
        raise ValueError(f"cannot read table {path}: {e}") from None


WHOLE = re.compile(r"[+-]?[0-9]+$")


def numbers(cells):
    """The cells of a column (text) as numbers: Python ints where every cell is a whole number written as one,
    else a float64 array; ValueError for a cell that is no finite number."""
    texts = [c.strip() for c in cells]
    if all(WHOLE.match(t) for t in texts):
        return [int(t) for t in texts]
    values = np.array([float(t) for t in texts])
    if not np.all(np.isfinite(values)):
        raise ValueError("its values must be finite numbers")
    return values


def read_cells(path):
    """(column names, times, [the text of each cell, a list a column]) of a table as read_table reads it,
    the cells other than time left as text (an FMI 3.0 array's cells hold several numbers: "1 2")."""
    path = Path(path)
    if not path.is_file():   # a device or a FIFO would be read for ever
        raise ValueError(f"cannot read table {path}: not a file")
    try:
        with open(path, newline="") as f:
            rows = [row for row in csv.reader(f) if row and not row[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"cannot read table {path}: {getattr(e, 'strerror', None) or e}") from None
    if not rows:
        raise ValueError(f"table {path} is empty: it needs a header row (time, then a name per column) and rows")
    header = [h.strip().strip('"') for h in rows[0]]
    if header[0] != "time" or len(header) < 2:
        raise ValueError(f"table {path}: its header must be time, then a name per column (got {','.join(header)})")
    if len(rows) < 2:
        raise ValueError(f"table {path} has a header and no rows")
    for number, row in enumerate(rows[1:], 1):
        if len(row) != len(header):
            raise ValueError(f"table {path}: row {number} after the header has {len(row)} values, the header "
                             f"{len(header)} names")
    try:
        times = np.array([float(row[0]) for row in rows[1:]])
    except ValueError as e:
        raise ValueError(f"cannot read table {path}: {e}") from None
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise ValueError(f"table {path} needs finite values and times that do not decrease")
    return header, times, [[row[i] for row in rows[1:]] for i in range(1, len(header))]


def sampler(times, values, linear):
    """A function t -> the table's value: linear between rows, or held from each row to the next; at a
    repeated time the later row holds from that time on; the first and last values hold outside."""
    # held values keep their type: a whole number (int) reaches an Integer input exactly, whatever its size
    tl, last = [float(t) for t in times], len(times) - 1
    vl = [float(v) if linear or not isinstance(v, int) else v for v in values]

    def row(t):   # the last row at or before t (t_i <= t < t_(i+1)), a time k h a rounding short of t_i being t_i
        return bisect_right(tl, t + 1e-12 * (1.0 + abs(t))) - 1

    def hold(t):
        return vl[max(row(t), 0)]

    def interpolate(t):
        i = row(t)
        if i < 0:
            return vl[0]
        if i == last or t == tl[i]:
            return vl[i]
        return (vl[i + 1] - vl[i]) / (tl[i + 1] - tl[i]) * (t - tl[i]) + vl[i]
    f = interpolate if linear else hold
    f.values = vl   # every value it gives at a row (for a check of their type)
    return f


def _table(a, name, folder):
    if a["interpolation"] not in ("linear", "hold"):
        raise ValueError(f"signal {name}: interpolation must be linear or hold (got {a['interpolation']!r})")
    try:
        header, times, columns = read_table(folder / a["file"])
        if len(columns) != 1:
            raise ValueError(f"table {folder / a['file']} has {len(columns)} value columns; a signal takes one "
                             f"(header time,value)")
    except ValueError as e:
        raise ValueError(f"signal {name}: {e}") from None
    return sampler(times, columns[0], a["interpolation"] == "linear")
