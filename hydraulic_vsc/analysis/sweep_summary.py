"""The lines that end a sweep: its runs by status, and per metric the range over the runs that gave it and
how many runs meet the paper's target for it (hydraulic_vsc.analysis.targets). The table is read row by row,
so a sweep of a million runs is summed up without holding its rows."""
import csv
import math
from collections import Counter

from . import targets
from .metrics import NAMES


def of_table(path):
    """({status: count}, summary lines) of a sweep's table.csv."""
    with open(path, newline="") as f:
        return summary(csv.DictReader(f))


def summary(rows):
    """({status: count}, summary lines) of sweep table rows (dicts of text or numbers, empty where undefined)."""
    counts, stats = Counter(), {}   # metric -> [min, max, runs giving it, runs meeting its target]
    for r in rows:
        counts[r.get("status") or "not run"] += 1
        if r.get("status") != "ok":
            continue
        for m in NAMES:
            if m not in r:
                continue
            value, s = _number(r[m]), stats.setdefault(m, [math.inf, -math.inf, 0, 0])
            if value is not None:
                s[0], s[1], s[2] = min(s[0], value), max(s[1], value), s[2] + 1
            s[3] += m in targets.TARGETS and targets.met(m, value)
    total = sum(counts.values())
    out = [f"{total} run{'s' * (total != 1)}: " + ", ".join(f"{n} {status}" for status, n in counts.most_common())]
    if stats:   # a system without the paper's loop has no metrics
        out.append(f"{'metric':<22}{'min':>11}{'max':>11}  runs meeting the paper's target")
    for m, (low, high, given, meeting) in stats.items():
        span = f"{low:>11.4g}{high:>11.4g}" if given else f"{'-':>11}{'-':>11}"
        goal = f"{meeting} of {counts['ok']} ({targets.TARGETS[m][2]})" if m in targets.TARGETS else "-"
        out.append(f"{m:<22}{span}  {goal:<24}" + (f"  undefined in {counts['ok'] - given}"
                                                    if given < counts["ok"] else ""))
    return counts, out


def _number(cell):
    if cell is None or cell == "":
        return None
    try:
        return float(cell)
    except ValueError:
        return None
