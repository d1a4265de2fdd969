"""hydraulic-vsc report: rerun the paper's experiments and write docs/REPRODUCTION.md with its figures.

Every number in the report comes from a run made here, through the shipped scenarios (ideal-*, fig*-printed,
fig*-rate, design-*, rig-*, remedy-*, faults/*, robustness-rig*, robustness-*-adaptive*); the runs' files stay under BUILD/report/ for inspection.
"""
import math
import platform
import time
from pathlib import Path

import numpy as np

from ..controller import reaching_time
from ..plant import PlantParameters

from ..files import atomic_open
from . import adaptive_report, beyond, delay_model, plots, targets
from .metrics import step_index
from .report_faults import fault_section
from .report_figures import CHATTER_FLOOR, figures_section
from .reporting import LAWS, SHORT, Runner, controller_of, fmt, step_size, table

TARGETS = targets.TARGETS     # the project's one definition (hydraulic_vsc.analysis.targets)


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




# --- 3. the design targets -------------------------------------------------------------------------------
DESIGN = {1: ("design-constant", "rig-constant"), 2: ("design-proportional", "rig-proportional"),
          3: ("design-power", "rig-power")}
GAINS = {1: ("K_sigma",), 2: ("K_sigma", "K_p"), 3: ("alpha", "K_sigma")}


def violations(row):
    """[(metric, value)] of the targets a run misses; a run that never reaches misses the reaching target."""
    if row["status"] != "ok":
        return [("run", row["status"])]
    return [(m, row.get(m)) for m in targets.missed(row)]


def badness(row):
    """Sort key: fewest missed targets, then the least total excess over them."""
    missed = violations(row)
    excess = sum(targets.excess(m, v) if m in TARGETS else 10.0 for m, v in missed)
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
           f"Targets (`hydraulic_vsc.analysis.targets`, the same as the run summary's and section 9's): "
           f"{targets.TEXT}. For each law, model and coupling, the best run of the sweep (fewest targets missed, "
           "then the least excess over them). Design model: static valve, 4 s runs; rig model: valve lag "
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


# --- 7. the prototype's claims ----------------------------------------------------------------------------
def prototype_section(run, facts):
    out = ["## 7. The claims of the quick prototype, checked", ""]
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
    out += beyond.summary_line(facts)
    out += adaptive_report.summary_line(facts)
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
        prototype_section(run, facts) + fault_section(run, figures, facts) + beyond.section(run, figures, facts) + \
        adaptive_report.section(run, figures, facts)
    elapsed = time.perf_counter() - started
    head = ["# Reproduction of the paper's experiments",
            f"Generated by `hydraulic-vsc report` in {elapsed:.0f} s on {platform.machine()} "
            f"({platform.python_implementation()} {platform.python_version()}); every number below comes from "
            "the runs it made (their files are under BUILD/report/). Metrics are defined in the README.", ""]
    with atomic_open(out) as f:
        f.write("\n".join(head + summary(facts) + body) + "\n")
    return out
