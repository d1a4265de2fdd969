"""hydraulic-vsc report: rerun the paper's experiments and write docs/REPRODUCTION.md with its figures.

Every number in the report comes from a run made here, through the shipped scenarios (ideal-*, fig*-printed,
fig*-rate, design-*, rig-*, remedy-*, faults/*); the runs' files stay under BUILD/report/ for inspection.
"""
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..controller import ControllerParameters, reaching_time
from ..plant import PlantParameters

from .. import api, sweep
from ..files import atomic_open
from . import delay_model, metrics, plots
from .metrics import NAMES, ripple, step_index

TARGETS = {"reaching_time_s": 0.65, "overshoot_pct": 10.0, "steady_state_error_N": 10.0, "chattering_rms_N": 5.0}
CHATTER_FLOOR = 1.0     # N: a ripple smaller than this is not the chattering the paper describes
U_FLOOR = 1e-4          # of u (0.012 um of spool travel): below it u has no fast oscillation
TARGET_TEXT = ("reaching time <= 0.65 s (the paper's 'about 0.5 s'), overshoot < 10 %, steady-state error < 10 N, "
               "chattering RMS < 5 N (the paper's 'without chattering')")
LAWS = {1: "constant", 2: "constant plus proportional", 3: "power"}
SHORT = {"reaching_time_s": "T_r [s]", "band_time_s": "5 % band [s]", "rise_time_s": "rise [s]",
         "overshoot_pct": "overshoot [%]", "steady_state_error_N": "e_ss [N]", "chattering_rms_N": "chatter [N]",
         "chattering_freq_Hz": "chatter [Hz]", "control_activity": "activity [1/s]"}


def fmt(v):
    if v is None:
        return "never"
    if isinstance(v, str):
        return v
    return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"


def table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(fmt(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def controller_of(scenario, point=None):
    """ControllerParameters of a scenario's controller with the controller.* values of a sweep point (or a
    table row) applied."""
    values = {**scenario.parameters, **(point or {})}
    return ControllerParameters(**{k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")})


def step_size(scenario):
    spec = scenario.signals["controller.F_d"]
    return abs(spec["final"] - spec["initial"])


class Runner:
    """Runs shipped scenarios' sweeps into BUILD/report/NAME, once each."""

    def __init__(self, build_dir, workers, progress, say):
        self.build_dir, self.workers, self.progress, self.say = build_dir, workers, progress, say
        self.done = {}
        self._read = {}   # (scenario, run's file) -> its Results: several sections read the same runs

    def __call__(self, name):
        if name not in self.done:
            sc = api.load_scenario(name)
            self.say(f"{name}: {sc.description}")
            out = Path(self.build_dir) / "report" / name
            rows, path = sweep.run(sc, out_dir=out, workers=self.workers, build_dir=self.build_dir,
                                   progress=self.progress)
            self.done[name] = (sc, rows, path)
        return self.done[name]

    def results(self, name, row):
        key = (name, row["file"])
        if key not in self._read:
            self._read[key] = api.read_csv(self.done[name][2].parent / row["file"])
        return self._read[key]


# --- 1. the theory check ---------------------------------------------------------------------------------
THEORY = (("ideal-constant", "constant, eq (16)"), ("ideal-proportional", "constant plus proportional, eq (18)"),
          ("ideal-power", "power, eq (20)"))


def theory(run, figures, facts):
    out = ["## 1. Theory check: the ideal limit",
           "Static valve (x_sp = k_sp u, the design model of eq 22), gauss-seidel coupling (no extra delay), "
           "the exchange step shrinking from 3 ms. The reaching time should tend to the formula.", ""]
    series, body = [], []
    for name, label in THEORY:
        sc, rows, _ = run(name)
        formula = reaching_time(controller_of(sc), step_size(sc))
        steps = [r["step"] for r in rows]
        times = [r["reaching_time_s"] for r in rows]
        series.append((label, steps, times, formula))
        for r in rows:
            t = r["reaching_time_s"]
            body.append([label, f"{r['step'] * 1e3:g}", formula, t,
                         "" if t is None else f"{100 * (t - formula) / formula:+.2f}"])
        smallest = min(rows, key=lambda r: r["step"])
        if smallest["reaching_time_s"] is not None:
            facts.setdefault("theory", []).append(
                f"{label}: {fmt(smallest['reaching_time_s'])} s at {smallest['step'] * 1e3:g} ms against "
                f"{fmt(formula)} s ({fmt(max(rows, key=lambda r: r['step'])['reaching_time_s'])} s at 3 ms)")
    out.append(table(["law", "step h [ms]", "formula T_r [s]", "simulated T_r [s]", "error [%]"], body))
    plots.convergence(series, figures / "theory-convergence.png", "Reaching time against exchange step (static valve)")
    out += ["", "![convergence](figures/theory-convergence.png)", "",
            "The error at 3 ms is the delay of the velocity term (section 4); it falls about in proportion to h. "
            "Eq (18) is used with 1/K_p in front (the printed 1/K_sigma is a typo: the units do not work).", ""]
    return out


# --- 2. the figures --------------------------------------------------------------------------------------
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


# --- 3. the design targets -------------------------------------------------------------------------------
DESIGN = {1: ("design-constant", "rig-constant"), 2: ("design-proportional", "rig-proportional"),
          3: ("design-power", "rig-power")}
GAINS = {1: ("K_sigma",), 2: ("K_sigma", "K_p"), 3: ("alpha", "K_sigma")}


def violations(row):
    """[(metric, value)] of the targets a run misses; a run that never reaches misses the reaching target."""
    if row["status"] != "ok":
        return [("run", row["status"])]
    return [(m, row.get(m)) for m, limit in TARGETS.items() if row.get(m) is None or row[m] > limit]


def badness(row):
    """Sort key: fewest missed targets, then the least total excess over them."""
    missed = violations(row)
    excess = sum(10.0 if v is None or isinstance(v, str) else v / TARGETS[m] - 1 for m, v in missed)
    return len(missed), excess


def design_rows(run, law):
    """{(model, coupling): [(scenario, row)]} of every design sweep run for one law."""
    groups = {}
    for name, model in ((DESIGN[law][0], "design"), ("design-jacobi", "design"), (DESIGN[law][1], "rig")):
        sc, rows, _ = run(name)
        for r in rows:
            p = controller_of(sc, r)
            if p.reaching_law != law:
                continue
            coupling = r.get("coupling") or sc.coupling
            groups.setdefault((model, coupling), []).append((sc, r, p))
    return groups


def misses_text(missed):
    return ", ".join(SHORT.get(m, m) for m, _ in missed)


def gains_text(p, law):
    return ", ".join(f"{g} = {fmt(getattr(p, g))}" for g in GAINS[law])


def design_section(run, facts):
    out = ["## 3. The design targets at the paper's 3 ms step",
           f"Targets: {TARGET_TEXT}. For each law, model and coupling, the best run of the sweep (fewest targets "
           "missed, then the least excess over them). Design model: static valve, 4 s runs; rig model: valve lag "
           "35 ms, 20 s runs; F_d steps by 1000 N at 0.5 s. The full sweeps follow the summary.", ""]
    summary, full = [], []
    for law in (1, 2, 3):
        groups = design_rows(run, law)
        for (model, coupling), entries in sorted(groups.items()):
            sc, best, p = min(entries, key=lambda e: badness(e[1]))
            missed = violations(best)
            summary.append([LAWS[law], model, coupling, gains_text(p, law),
                            *(best.get(m) for m in TARGETS),
                            "meets all" if not missed else "misses " + misses_text(missed)])
            for sc_, r, p_ in entries:
                missed_r = violations(r)
                full.append([LAWS[law], model, coupling, gains_text(p_, law), *(r.get(m) for m in TARGETS),
                             r.get("chattering_freq_Hz"), misses_text(missed_r) if missed_r else "ok"])
    headers = ["law", "model", "coupling", "gains (rate form)", *(SHORT[m] for m in TARGETS)]
    out += [table([*headers, "verdict"], summary), ""]
    met = [r for r in summary if r[-1] == "meets all"]
    facts["design"] = f"{len(met)} of {len(summary)} law/model/coupling combinations meet all four targets at 3 ms"
    out.append(f"**{facts['design']}.**")
    out += ["", "### The sweeps", "", table([*headers, "chatter [Hz]", "misses"], full), ""]
    return out


# --- 4. why: the delay of the velocity term --------------------------------------------------------------
def cause_section(run, facts):
    pp = PlantParameters()
    k_h = delay_model.hydraulic_stiffness(pp.beta, pp.A_i, pp.A_o, pp.V_i, pp.V_o)
    out = ["## 4. Why: the velocity term of eq (22) acts late",
           "With Table 1, eq (22)'s velocity term u_c cancels the compression of the chambers by the piston's "
           f"motion, k_h v with k_h = beta (A_i^2/V_i + A_o^2/V_o) = {k_h:.4g} N/m, against a load spring "
           f"k_e = {pp.k_e:g} N/m. With the rate-form gains the reaching term u_n is small beside it (section 7). When "
           "u_c acts a time d late, the uncancelled k_h d dv/dt turns the closed loop into "
           "T F'' + F' = -gamma(sigma) with T = k_h d / k_e (`hydraulic_vsc.analysis.delay_model`): the held "
           "command over a step makes d = h/2, the valve lag adds tau, jacobi coupling adds h. For the constant "
           "law the model predicts the reaching time and overshoot in closed form; beside the runs:", ""]
    rows = []
    for name, model in (("design-constant", "design"), ("rig-constant", "rig")):
        sc, runs, _ = run(name)
        for r in runs:
            coupling = r.get("coupling") or sc.coupling
            if r["status"] != "ok" or r.get("reaching_time_s") is None:
                continue
            d = delay_model.delay(sc.step, pp.tau, coupling, model == "rig")
            T = delay_model.effective_lag(k_h, pp.k_e, d)
            t_r, overshoot = delay_model.constant_law_response(r["controller.K_sigma"], T, step_size(sc))
            rows.append([model, coupling, r["controller.K_sigma"], f"{d * 1e3:g}", T, t_r, r["reaching_time_s"],
                         overshoot, r["overshoot_pct"]])
            facts.setdefault("lag", {})[(model, coupling)] = T
            facts.setdefault("model_error", []).append(abs(t_r - r["reaching_time_s"]) / r["reaching_time_s"])
    out.append(table(["model", "coupling", "K_sigma [N/s]", "d [ms]", "T [s]", "T_r model [s]", "T_r run [s]",
                      "overshoot model [%]", "overshoot run [%]"], rows))
    lag = facts.get("lag", {})
    _, rig, _ = run("rig-constant")
    pairs = {}
    for r in rig:
        pairs.setdefault(r["controller.K_sigma"], {})[r["coupling"]] = r.get("reaching_time_s")
    spread = max(abs(c["jacobi"] - c["gauss-seidel"]) / c["gauss-seidel"] for c in pairs.values()
                 if None not in c.values() and len(c) == 2)
    sc, jacobi, _ = run("design-jacobi")
    diverged = [r for r in jacobi if r["status"] != "ok" or (r.get("overshoot_pct") or 0) > 100]
    out += ["", "So at 3 ms a gain that reaches in about 0.5 s overshoots and a gain low enough not to overshoot is "
            "slow: the targets conflict through T, which shrinks with h (section 1). The valve lag makes T "
            f"{lag[('rig', 'gauss-seidel')] / lag[('design', 'gauss-seidel')]:.0f} times longer on the rig. "
            f"Under jacobi coupling on the design model {len(diverged)} of {len(jacobi)} runs (design-jacobi, all "
            "three laws) overshoot by more than 100 %: the extra step of delay against the hydraulic mode "
            "(section 5) makes the loop unstable, whatever the gain. On the rig the valve lag filters that mode: "
            f"the constant law's reaching times under the two couplings differ by {100 * spread:.0f} % at most.", ""]
    return out


def mode_section(run, facts):
    pp = PlantParameters()
    k_h = delay_model.hydraulic_stiffness(pp.beta, pp.A_i, pp.A_o, pp.V_i, pp.V_o)
    f_mode = np.sqrt((k_h + pp.k_e) / pp.m_a) / (2 * np.pi)
    h = 0.003
    alias = abs(f_mode - round(f_mode * h) / h)
    sc, rows, _ = run("fig2-printed")
    freqs = ", ".join(fmt(r.get("chattering_freq_Hz")) for r in rows)
    facts["mode"] = (f_mode, alias, freqs)
    out = ["## 5. The hydraulic mode and the 3 ms step",
           f"The actuator's hydraulic mode is at sqrt((k_h + k_e)/m_a) / 2 pi = {f_mode:.0f} Hz, above the "
           f"{0.5 / h:.1f} Hz Nyquist frequency of the 3 ms exchange: sampled, it appears at {alias:.0f} Hz. The "
           f"printed gains of Fig. 2 chatter at {freqs} Hz: the aliased mode. The rate-form gains are about 500 "
           "times smaller (K_sigma = 5e-8 m^5/s is 5e-8 / (V_i/beta) = "
           f"{5e-8 / (pp.V_i / pp.beta):.3g} N/s) and excite it far less (section 3's chatter columns).", ""]
    return out


# --- 6. remedies beyond the paper ----------------------------------------------------------------------
REMEDIES = (("remedy-design", "design"), ("remedy-rig", "rig"))


def remedy_section(run, facts):
    out = ["## 6. Remedies beyond the paper (controller options, off by default)",
           "Two options of the controller FMU, both 0 (off) by default: `T_lead` [s] makes the velocity term use "
           "v + T_lead dv/dt, the slope taken from the last two samples, to make up for the lateness d of "
           "section 4; `phi` [N] is a boundary layer, sgn(sigma) -> sat(sigma/phi), against the relay's limit "
           "cycle once the lag is gone. T_lead must match d: leading by more than d makes T negative, and the "
           "loop unstable (e.g. T_lead = 1.5 ms at a 1 ms step).", ""]
    rows = []
    for name, model in REMEDIES:
        sc, runs, _ = run(name)
        for r in runs:
            p = controller_of(sc, r)
            missed = violations(r)
            rows.append([model, LAWS[p.reaching_law], gains_text(p, p.reaching_law), p.T_lead * 1e3, p.phi,
                         *(r.get(m) for m in TARGETS),
                         "meets all" if not missed else misses_text(missed)])
            if not missed:
                facts.setdefault("remedy", []).append(f"{LAWS[p.reaching_law]} law on the {model} model "
                                                      f"(T_lead = {p.T_lead * 1e3:g} ms, phi = {p.phi:g} N)")
    out.append(table(["model", "law", "gains", "T_lead [ms]", "phi [N]", *(SHORT[m] for m in TARGETS), "misses"],
                     rows))
    sc, rig, _ = run("remedy-rig")
    best = min(rig, key=badness)
    if violations(best):
        out += ["", "On the rig the valve lag is a first-order lag, not a delay, and a lead of v extrapolated 12 "
                "steps from two samples only approximates its inverse. The best rig setting here reaches in "
                f"{fmt(best.get('reaching_time_s'))} s with {fmt(best.get('overshoot_pct'))} % overshoot and "
                f"{fmt(best.get('steady_state_error_N'))} N error (against {fmt(rig[0].get('reaching_time_s'))} s, "
                f"{fmt(rig[0].get('overshoot_pct'))} % without the options).", ""]
    return out


# --- 8. faults of the rig --------------------------------------------------------------------------------
FAULTS = ("nominal", "supply-drop", "stiffness-soft", "stiffness-stiff", "entrained-air", "force-noise",
          "force-quantisation", "velocity-noise", "encoder-velocity", "valve-saturation", "valve-sticking")


def fault_rows(run, name):
    """[(law, step metrics row, fault metrics or None)] of one fault scenario's runs."""
    sc, rows, _ = run(f"faults/{name}")
    onset = min((e["time"] for e in sc.events), default=None)
    out = []
    for r in rows:
        p = controller_of(sc, r)
        fault = None
        if onset is not None and r["status"] == "ok":
            res = run.results(f"faults/{name}", r)
            fault = metrics.after_fault(res.time, res["plant.F"], res["controller.F_d"], onset)
        out.append((LAWS[p.reaching_law], r, fault))
    return sc, onset, out


def fault_verdict(runs):
    """One line on how the laws coped: all within the band, or each law's recovery."""
    faults = [(law, f) for law, _, f in runs if f is not None]
    if all(f["recovery_time_s"] == 0.0 for _, f in faults):
        peaks = [f["fault_peak_N"] for _, f in faults]
        return f"All three laws stay within 5 % of the step (peak {fmt(min(peaks))} to {fmt(max(peaks))} N)"
    return "Laws: " + "; ".join(f"{law} " + ("stays within 5 %" if f["recovery_time_s"] == 0.0 else
                                  f"back within 5 % in {fmt(f['recovery_time_s'])} s"
                                  if f["recovery_time_s"] is not None else "still outside 5 % at the end")
                     for law, f in faults)


def fault_section(run, figures, facts):
    out = ["## 8. Faults of the rig (issue 6)",
           "Each fault of `scenarios/faults/` runs the three laws with the gains of section 1 (a 0.5 s reaching "
           "time by eqs 16, 18, 20) on the design model, with the rig's sensors (the RigSensor FMU) between plant "
           "and controller; F_d steps by 1000 N at 0.5 s. 'peak' is the largest |F - F_d| from the fault's onset, "
           "'recovery' the time from the onset until |F - F_d| is back within 5 % of the step for good (0: it "
           "never left; 'never': still outside at 5 s); e_ss and chatter are over the last second, as in "
           "section 3; T_r and overshoot belong to the reference step. `hydraulic-vsc sweep faults/NAME` reruns "
           "one fault.", ""]
    rows, groups, verdicts, by = [], [], [], {}
    for name in FAULTS:
        sc, onset, runs = fault_rows(run, name)
        groups.append((name, [(law, run.results(f"faults/{name}", r)) for law, r, _ in runs if r["status"] == "ok"]))
        for law, r, fault in runs:
            by[name, law] = (r, fault)
            rows.append([name, law, r.get("reaching_time_s"), r.get("overshoot_pct"),
                         fault["fault_peak_N"] if fault else "-", fault["recovery_time_s"] if fault else "-",
                         r.get("steady_state_error_N"), r.get("chattering_rms_N")])
        if name != "nominal":
            text = sc.description.split(": ", 1)[-1].split("; the three")[0]
            verdicts.append(f"- **{name}**: {text}. " + (fault_verdict(runs) if onset is not None else
                                                         "A fault from the start: see T_r and overshoot") + ".")
    out.append(table(["fault", "law", "T_r [s]", "overshoot [%]", "peak [N]", "recovery [s]", "e_ss [N]",
                      "chatter [N]"], rows))
    plots.panels(groups, figures / "faults.png", "Faults of the rig: F for the three laws (scenarios/faults/)")
    out += ["", *verdicts, "", "![faults](figures/faults.png)", ""]

    def e_ss(name):
        return [by[name, law][0].get("steady_state_error_N") for law in LAWS.values()]
    def T_r(name):
        return by[name, "constant"][0].get("reaching_time_s")
    stiff = {law: by["stiffness-stiff", law][1] for law in LAWS.values()}
    constant = run.results("faults/stiffness-stiff", by["stiffness-stiff", "constant"][0])
    F_at = np.interp([3.0, 5.0], constant.time, constant["plant.F"])
    rate, K = (F_at[0] - F_at[1]) / 2.0, by["stiffness-stiff", "constant"][0]["controller.K_sigma"]
    calm = [name for name in FAULTS if all(by[name, law][1] and by[name, law][1]["recovery_time_s"] == 0.0
                                           for law in LAWS.values())]
    out += ["What the runs show:",
            f"- After the stiffness jump to 5 k_e the error is {fmt(stiff['constant']['fault_peak_N'])} N. "
            f"The constant law closes it at about its fixed rate K_sigma = {fmt(K)} N/s (the force falls by "
            f"{fmt(rate)} N/s over 3 s to 5 s) and is still "
            f"{fmt(e_ss('stiffness-stiff')[0])} N off in the last second; the proportional and power laws, whose "
            "reaching rate grows with |sigma|, recover "
            f"({fmt(stiff['constant plus proportional']['recovery_time_s'])} s and "
            f"{fmt(stiff['power']['recovery_time_s'])} s), which is the paper's case for them.",
            "- Softening to 0.2 k_e makes the lag of the sliding dynamics, T = k_h d / k_e (section 4), five times "
            f"longer: every law swings slowly past the reference, e_ss {fmt(min(e_ss('stiffness-soft')))} to "
            f"{fmt(max(e_ss('stiffness-soft')))} N in the last second.",
            "- The velocity measurement is the weak point: u_c of eq (22) passes v to the valve with a large gain, "
            f"so 1 mm/s of velocity noise costs e_ss {fmt(min(e_ss('velocity-noise')))} to "
            f"{fmt(max(e_ss('velocity-noise')))} N, where 5 N of force noise costs {fmt(min(e_ss('force-noise')))} "
            f"to {fmt(max(e_ss('force-noise')))} N. A velocity differenced from a 1 um encoder costs "
            f"{fmt(min(e_ss('encoder-velocity')))} to {fmt(max(e_ss('encoder-velocity')))} N.",
            f"- Within the 5 % band throughout, for all three laws: {', '.join(calm) or 'none of the faults'}. The "
            "sticking spool (during the rise) and the 2 um travel limit slow the reaching: T_r "
            f"{fmt(T_r('valve-sticking'))} and {fmt(T_r('valve-saturation'))} s against {fmt(T_r('nominal'))} s "
            "fault-free (constant law).", ""]
    lost = [name for name in FAULTS if any(by[name, law][1] and by[name, law][1]["recovery_time_s"] is None
                                           for law in LAWS.values())]
    facts["faults"] = (len(FAULTS) - 1, lost)
    return out


# --- 7. the prototype's claims ----------------------------------------------------------------------------
def prototype_section(run, facts):
    out = ["## 7. The claims of the quick prototype (issue 3), checked", ""]
    rows = []
    shares = []
    for form in ("rate", "printed"):
        name = f"fig3-{form}"
        _, runs, _ = run(name)
        res = run.results(name, runs[0])
        after = res.time >= res.time[step_index(res["controller.F_d"])]
        rms = {c: float(np.sqrt(np.mean(res[f"controller.{c}"][after] ** 2))) for c in ("u_c", "u_n")}
        shares.append(f"{form} gains: RMS u_c / RMS u_n = {rms['u_c'] / rms['u_n']:.3g}")
        facts.setdefault("share", {})[form] = rms["u_c"] / rms["u_n"]
    share = facts["share"]
    rows.append(["With Table 1 the velocity term of eq (22) carries most of the command",
                 "confirmed for the rate-form gains, reversed for the printed ones"
                 if share["rate"] > 1 > share["printed"] else
                 "confirmed" if min(share.values()) > 1 else "refuted" if max(share.values()) < 1 else "mixed",
                 "; ".join(shares) + " (Fig. 3 runs, after the step)"])
    _, printed, _ = run("fig2-printed")
    _, rate, _ = run("fig2-rate")
    f_mode, alias, _ = facts["mode"]
    ring = [r for r in printed if (r.get("chattering_rms_N") or 0) > CHATTER_FLOOR and
            abs((r.get("chattering_freq_Hz") or 0) - alias) < 10]
    quiet = [r for r in rate if (r.get("chattering_rms_N") or 0) < CHATTER_FLOOR]
    rows.append([f"At 3 ms the {f_mode:.0f} Hz hydraulic mode aliases and the constant law rings",
                 f"confirmed for the printed gains ({len(ring)} of {len(printed)} ring near {alias:.0f} Hz); "
                 f"refuted for the rate-form gains ({len(quiet)} of {len(rate)} below {CHATTER_FLOOR:g} N)",
                 "chatter of fig2-printed: " + ", ".join(f"{fmt(r.get('chattering_rms_N'))} N at "
                                                         f"{fmt(r.get('chattering_freq_Hz'))} Hz" for r in printed)])
    _, design, _ = run("design-constant")
    _, rig, _ = run("rig-constant")
    common = sorted({r["controller.K_sigma"] for r in design} & {r["controller.K_sigma"] for r in rig
                                                                 if r["coupling"] == "gauss-seidel"})
    pairs = [(next(r for r in design if r["controller.K_sigma"] == K),
              next(r for r in rig if r["controller.K_sigma"] == K and r["coupling"] == "gauss-seidel")) for K in common]
    bounded = all(r["status"] == "ok" and (r.get("steady_state_error_N") or 0) < 1000 for r in rig)
    slower = all((b.get("reaching_time_s") or math.inf) > (a.get("reaching_time_s") or 0) for a, b in pairs)
    rows.append(["A 35 ms valve lag slows and destabilises the loop",
                 ("slows: confirmed" if slower else "slows: refuted") + "; destabilises: " +
                 ("only as lost damping (more overshoot), no run diverges" if bounded else "confirmed, runs diverge"),
                 "; ".join(f"K_sigma = {fmt(a['controller.K_sigma'])}: T_r {fmt(a.get('reaching_time_s'))} -> "
                           f"{fmt(b.get('reaching_time_s'))} s, overshoot {fmt(a.get('overshoot_pct'))} -> "
                           f"{fmt(b.get('overshoot_pct'))} %" for a, b in pairs) + " (design -> rig, gauss-seidel)"])
    _, jacobi, _ = run("design-jacobi")
    wild = [r for r in jacobi if (r.get("overshoot_pct") or 0) > 100]
    rig_wild = [r for r in rig if r["coupling"] == "jacobi" and (r.get("overshoot_pct") or 0) > 100]
    rows.append(["Jacobi coupling's extra step of delay can make the loop unstable",
                 f"confirmed on the design model ({len(wild)} of {len(jacobi)} runs); not on the rig "
                 f"({len(rig_wild)} of {len([r for r in rig if r['coupling'] == 'jacobi'])})",
                 "design-jacobi overshoot: " + ", ".join(f"{fmt(r.get('overshoot_pct'))} %" for r in jacobi)])
    out.append(table(["the prototype said", "our runs", "evidence"], rows))
    return out + [""]


def summary(facts):
    out = ["## Summary"]
    out += ["- Theory check (static valve, shrinking step): " + "; ".join(facts.get("theory", [])) + "."]
    for form in ("printed", "rate"):
        tally = facts.get(form, {})
        out.append(f"- The paper's statements with the {form} gains: " +
                   ", ".join(f"{n} {v}" for v, n in sorted(tally.items())) + " (section 2).")
    lag = facts.get("lag", {})
    if lag:
        out.append(f"- The cause (section 4): the velocity term acts late, a lag T = k_h d / k_e on the sliding "
                   f"dynamics: T = {fmt(lag.get(('design', 'gauss-seidel')))} s on the design model at 3 ms and "
                   f"{fmt(lag.get(('rig', 'gauss-seidel')))} s with the 35 ms valve lag; this model predicts the "
                   f"constant law's reaching time within {100 * max(facts['model_error']):.0f} % in every run.")
    out.append(f"- Design targets (section 3): {facts.get('design', '')}.")
    f_mode, alias, freqs = facts["mode"]
    out.append(f"- The printed gains chatter at {freqs} Hz, the {f_mode:.0f} Hz hydraulic mode aliased by the "
               f"3 ms step (section 5).")
    share = facts.get("share", {})
    if share:
        out.append(f"- The velocity term u_c carries {share['rate']:.0f} times the reaching term u_n (RMS, Fig. 3, "
                   f"rate-form gains); with the printed gains u_n is {1 / share['printed']:.1f} times u_c "
                   "(section 7).")
    met = facts.get("remedy", [])
    out.append("- Remedies (section 6): " + ("all targets met by the " + "; ".join(met) if met else
                                            "no setting meets all targets") + ".")
    count, lost = facts.get("faults", (0, []))
    if count:
        out.append(f"- Faults of the rig (section 8): {count} faults, three laws each; " +
                   (f"some law is still outside 5 % of the step at the end after {', '.join(lost)}" if lost else
                    "every law is back within 5 % of the step after every fault") + ".")
    return out + [""]


def write(out="docs/REPRODUCTION.md", workers=None, build_dir="build", progress=None, say=print):
    """Run everything and write the report and its figures; return the report's path."""
    started = time.perf_counter()
    out = Path(out)
    figures = out.parent / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    run = Runner(build_dir, workers, progress, say)
    facts = {}
    body = theory(run, figures, facts) + figures_section(run, figures, facts) + design_section(run, facts) + \
        cause_section(run, facts) + mode_section(run, facts) + remedy_section(run, facts) + \
        prototype_section(run, facts) + fault_section(run, figures, facts)
    elapsed = time.perf_counter() - started
    head = ["# Reproduction of the paper's experiments",
            f"Generated by `hydraulic-vsc report` in {elapsed:.0f} s on {platform.machine()} "
            f"({platform.python_implementation()} {platform.python_version()}); every number below comes from "
            "the runs it made (their files are under BUILD/report/). Metrics are defined in the README.", ""]
    with atomic_open(out) as f:
        f.write("\n".join(head + summary(facts) + body) + "\n")
    return out
