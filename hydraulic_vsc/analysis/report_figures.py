"""Section 2 of the report: the paper's statements on Figs. 2-7, each checked against the runs with a verdict."""
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import sweep
from . import plots
from .metrics import NAMES, ripple
from .reporting import SHORT, fmt, table

CHATTER_FLOOR = 1.0     # N: a ripple smaller than this is not the chattering the paper describes
U_FLOOR = 1e-4          # of u (0.012 um of spool travel): below it u has no fast oscillation


@dataclass
class Claim:
    text: str
    check: Callable   # (FigureRuns) -> (verdict, evidence)


@dataclass
class FigureRuns:
    rows: list            # the figure's runs, in the scenario's order
    axis: str             # the varied setting, or ""
    runner: object
    name: str
    form: str

    def sorted(self):
        return sorted(self.rows, key=lambda r: r[self.axis]) if self.axis else self.rows

    def other(self, figure):
        """The rows of another figure in the same gain form."""
        return self.runner(f"fig{figure}-{self.form}")[1]


REPRODUCED, NOT_REPRODUCED, NOT_COMPARABLE = "reproduced", "not reproduced", "not comparable"


def _values(rows, metric):
    return [r.get(metric) for r in rows]


def trend(metric, rising, label, floor=None):
    """The metric rises (or falls) with the figure's setting; below `floor` the effect is absent."""
    def check(f):
        rows = f.sorted()
        values = _values(rows, metric)
        evidence = f"{label}: " + ", ".join(fmt(v) for v in values) + f" for {f.axis.split('.')[-1]} = " + \
            ", ".join(fmt(r[f.axis]) for r in rows)
        if None in values:
            return NOT_COMPARABLE, evidence + " (a run never got there)"
        if floor is not None and max(values) < floor:
            return NOT_REPRODUCED, evidence + f" (all below {floor:g}: none to speak of)"
        pairs = list(zip(values, values[1:]))
        ok = all(b > a for a, b in pairs) if rising else all(b < a for a, b in pairs)
        return (REPRODUCED if ok else NOT_REPRODUCED), evidence
    return check


def near(metric, pick, target, low, high, label):
    """The value of `metric` in the row chosen by pick(rows) lies in [low, high] (the paper says `target`)."""
    def check(f):
        row = pick(f.sorted())
        v = row.get(metric)
        evidence = f"{label} = {fmt(v)} at {f.axis.split('.')[-1]} = {fmt(row[f.axis])} (paper: about {target:g}; " \
                   f"counted as agreeing within {low:g}..{high:g})" if f.axis else \
                   f"{label} = {fmt(v)} (paper: about {target:g}; agreeing within {low:g}..{high:g})"
        if v is None:
            return NOT_COMPARABLE, evidence
        return (REPRODUCED if low <= v <= high else NOT_REPRODUCED), evidence
    return check


def compare(metric, other_figure, relation, label, text):
    """This figure's first run against another figure's first run (Fig. 2's first is K_sigma = 4e-8, whose
    T_r = 1.2 s the paper quotes when it compares the laws)."""
    def check(f):
        mine, theirs = f.rows[0].get(metric), f.other(other_figure)[0].get(metric)
        evidence = f"{label}: {fmt(mine)} here, {fmt(theirs)} in Fig. {other_figure} ({text})"
        if mine is None or theirs is None:
            return NOT_COMPARABLE, evidence
        return (REPRODUCED if relation(mine, theirs) else NOT_REPRODUCED), evidence
    return check


def ripple_share(f):
    """Which part of the command carries the fast oscillation of u in the last second: u_n or u_c."""
    res = f.runner.results(f.name, f.rows[0])
    t = res.time
    last = t >= t[-1] - 1.0
    rms = {c: float(np.sqrt(np.mean(ripple(t[last], res[f"controller.{c}"][last]) ** 2))) for c in ("u_c", "u_n")}
    evidence = f"fast ripple of u_n {fmt(rms['u_n'])}, of u_c {fmt(rms['u_c'])} (RMS over the last second)"
    if max(rms.values()) < U_FLOOR:
        return NOT_REPRODUCED, evidence + f" (below {U_FLOOR:g}: u does not oscillate)"
    return (REPRODUCED if rms["u_n"] > rms["u_c"] else NOT_REPRODUCED), evidence


first, last = (lambda rows: rows[0]), (lambda rows: rows[-1])
CHATTER_RISES = trend("chattering_rms_N", True, "chatter [N]", CHATTER_FLOOR)

FIGURES = (
    (2, "constant law, three K_sigma", [
        Claim("When K_sigma increases, the reaching time becomes small", trend("reaching_time_s", False, "T_r [s]")),
        Claim("... but the chattering is high due to the high gain", CHATTER_RISES),
        Claim("The low gain makes the reaching time too long (T_r = 1.2 s)",
              near("reaching_time_s", first, 1.2, 0.9, 1.5, "T_r [s]")),
        Claim("... with a steady-state error (e_ss = 10 N)",
              near("steady_state_error_N", first, 10, 5, 20, "e_ss [N]")),
    ]),
    (3, "constant law, components for the nominal K_sigma", [
        Claim("The total control input, affected by the discontinuous part, is oscillatory", ripple_share),
        Claim("... slight high-frequency oscillations near the equilibrium manifold",
              near("chattering_rms_N", first, 10, 1, 50, "chatter [N]")),
    ]),
    (4, "constant plus proportional law, three K_p", [
        Claim("The reaching time is shorter than with only the constant law",
              compare("reaching_time_s", 2, lambda a, b: a < b, "T_r [s]", "its low gain, the paper's T_r = 1.2 s")),
        Claim("... with the same overshoot", compare("overshoot_pct", 2, lambda a, b: abs(a - b) <= 5, "overshoot [%]",
                                                     "its low gain; same within 5 points")),
        Claim("A small steady-state error (about 10 N) is observed",
              near("steady_state_error_N", last, 10, 5, 20, "e_ss [N]")),
        Claim("Making K_p large shortens the reaching time (section 3.4.4)",
              trend("reaching_time_s", False, "T_r [s]")),
        Claim("... but induces a large chattering (section 3.4.4)", CHATTER_RISES),
    ]),
    (5, "constant plus proportional law, components for the largest K_p", [
        Claim("A major reduction in chattering of the control effort (against the constant law, Fig. 3)",
              compare("control_activity", 3, lambda a, b: a <= 0.5 * b, "activity [1/s]", "at most half")),
        Claim("... the control input is smooth",
              compare("chattering_rms_N", 3, lambda a, b: a < b, "chatter [N]", "below the constant law's")),
    ]),
    (6, "power law, three alpha", [
        Claim("As alpha increases, the reaching time becomes smaller", trend("reaching_time_s", False, "T_r [s]")),
        Claim("... but the chattering is severe", CHATTER_RISES),
        Claim("... and the overshoot is high", trend("overshoot_pct", True, "overshoot [%]")),
        Claim("For alpha = 0.025 the reaching time is too long (T_r about 1 s)",
              near("reaching_time_s", first, 1.0, 0.75, 1.25, "T_r [s]")),
    ]),
    (7, "power law, components for alpha = 0.25", [
        Claim("A major reduction in the control effort (against the constant law, Fig. 3)",
              compare("control_activity", 3, lambda a, b: a <= 0.5 * b, "activity [1/s]", "at most half")),
        Claim("... but the regulation is poor, with severe chattering",
              compare("chattering_rms_N", 3, lambda a, b: a > b, "chatter [N]", "above the constant law's")),
    ]),
)


def figures_section(run, figures, facts):
    out = ["## 2. The figures: the paper's statements against the runs",
           "Each figure is run on the rig model (valve lag tau = 35 ms), F_d stepping from 0 to 1000 N at 5 s, "
           "3 ms exchange step, gauss-seidel (the controller samples at t_k and its command holds over the step, "
           "as on a digital controller), in two versions:",
           "- **printed**: the gains exactly as printed, entered in eq (22) in m^5/s (`gain_form` 2);",
           "- **rate**: gains in N/s (`gain_form` 1, d(sigma)/dt = -gamma on the design model) chosen by this rule: "
           "the nominal setting of each law reaches a 1000 N step in 0.5 s by its own formula, and the other two "
           "keep the paper's ratios to it. Constant law: K_sigma = 2000 N/s (eq 16), and 1600, 2400 for the "
           "printed 4:5:6 (the paper names 4e-8 and 5e-8 only; 6e-8 is our assumption for the third, 'high' gain). "
           "Constant plus proportional: K_p |sigma0| = K_sigma at the start, so eq (18) gives K_p = 2 ln 2 = "
           "1.386 1/s and K_sigma = 1386 N/s; K_p = 1.040 and 0.0693 keep 0.02:0.015:0.001. Power law: alpha = 0.25 "
           "(the nominal of Fig. 7) and K_sigma = 1000^0.75 / (0.75 x 0.5) = 474.2 from eq (20), kept for "
           "alpha = 0.075 and 0.025 as the paper keeps K_sigma.",
           "",
           "Verdicts: *reproduced* when the runs show the stated effect (for a number, within the stated band), "
           "*not reproduced* when they do not, *not comparable* when a run never reaches the surface.", ""]
    for number, title, claims in FIGURES:
        out.append(f"### Fig. {number}: {title}")
        for form in ("printed", "rate"):
            name = f"fig{number}-{form}"
            sc, rows, path = run(name)
            axes = sweep.axes_of(rows)
            axis = axes[0] if axes else ""
            image = f"figures/{name}.png"
            if axis:
                sweep.plot(path, figures.parent / image, f"Fig. {number} ({form} gains): {title}")
            else:
                plots.components(run.results(name, rows[0]), figures.parent / image,
                                 f"Fig. {number} ({form} gains): {title}")
            f = FigureRuns(rows, axis, run, name, form)
            out += ["", f"**{form} gains** (`{name}`): {sc.description}", ""]
            out.append(table([axis.split(".")[-1] if axis else "run", *(SHORT[m] for m in NAMES)],
                             [[r[axis] if axis else "nominal", *(r.get(m) for m in NAMES)] for r in rows]))
            verdicts = [[c.text, *c.check(f)] for c in claims]
            tally = facts.setdefault(form, {})
            for _, verdict, _ in verdicts:
                tally[verdict] = tally.get(verdict, 0) + 1
            out += ["", table(["the paper says", "verdict", "evidence"], verdicts), "", f"![{name}]({image})", ""]
    return out
