"""Section 9 of the report, beyond the paper (issue 11): the controller's structure 2 on the rig. Why it works
(the lag argument of section 4 applied to it), the cases of the issue's table, its margins, a Monte Carlo
study and the faults of section 8, each against eq (22)."""
import dataclasses
import math
from pathlib import Path

import numpy as np

from .. import api, sweep
from ..controller import ControllerParameters, ForceController, hydraulic_stiffness, rate_scale
from ..plant import HydraulicActuator, PlantParameters
from . import delay_model, metrics, plots, targets
from .report_faults import FAULTS
from .reporting import SHORT, controller_of, fmt, table

DESIGN, CASES, RANGE, MARGINS = "rig-targets", "rig-targets-cases", "rig-targets-range", "rig-targets-margins"
MONTE_CARLO = "robustness-rig"
MC_SAMPLES, MC_SEED = 150, 0      # per structure: about 3 minutes more for the report on 2 cores
NOMINAL = PlantParameters()
GAINS = ("K_sigma", "phi", "K_s", "lambda_v", "T_f")


def structure_of(p):
    return "eq (22)" if p.structure == 1 else "structure 2"


def case_of(row, coupling):
    """'rig', 'k_e x2', 'design model, jacobi', ... from a row's plant settings."""
    rig = row.get("plant.valve_dynamics", True)
    parts = ["rig" if rig else "design model"]
    for name, nominal, text in (("plant.k_e", NOMINAL.k_e, "k_e x{:g}"), ("plant.beta", NOMINAL.beta, "beta x{:.2g}")):
        if row.get(name, nominal) != nominal:
            parts.append(text.format(row[name] / nominal))
    if rig and row.get("plant.tau", NOMINAL.tau) != NOMINAL.tau:
        parts.append(f"tau {row['plant.tau'] * 1e3:g} ms")
    if (row.get("coupling") or coupling) == "jacobi":
        parts.append("jacobi")
    return ", ".join(parts)


def verdict(row):
    if row["status"] != "ok":
        return row["status"]
    lost = targets.missed(row)
    return "meets all" if not lost else "misses " + ", ".join(SHORT[m] for m in lost)


def loop(p, k_e, tau, h):
    """(crossover [rad/s], phase margin [deg]) of structure 2's linear loop within the layer on the rig.

    The load moves as v = F'/Z with Z = k_e + d s + m_a s^2 (the spring, damper and mass; k_e alone at low
    frequency), and the valve's flow is late by D = exp(-s h/2)/(1 + tau s): F' = D (lambda_v (k_h/Z) F' + g r)
    - (k_h/Z) F', so F'/r = D g / (1 + (k_h/Z)(1 - lambda_v D)); within the layer r = -(K_sigma/phi + K_s) sigma
    - (K_sigma/phi) K_s (integral of sigma), low-passed by T_f. Linear: the orifices at mid pressure."""
    g, a = rate_scale(p), p.K_sigma / p.phi
    s = 1j * np.logspace(-1, 3.5, 4000)
    D = np.exp(-s * h / 2) / (1 + tau * s)
    k = hydraulic_stiffness(p) / (k_e + NOMINAL.d * s + NOMINAL.m_a * s * s)   # the load's impedance, not k_e
    L = D * g / (1 + k * (1 - p.lambda_v * D)) * (a + p.K_s + a * p.K_s / s) / (s * (1 + p.T_f * s))
    i = np.flatnonzero(np.abs(L) >= 1.0)[-1]
    phase = np.degrees(np.unwrap(np.angle(L)))    # from -180 deg at low frequency (two integrators)
    return float(s[i].imag), float(180.0 + phase[i])


def design_text(p, h):
    k_h = hydraulic_stiffness(p)
    d = delay_model.delay(h, NOMINAL.tau, "gauss-seidel", True)
    T22, g = delay_model.effective_lag(k_h, NOMINAL.k_e, d), rate_scale(p)
    T2 = p.lambda_v * k_h * d / (NOMINAL.k_e * g)
    c = p.lambda_v * k_h * h / 2      # the velocity term h/2 late on the design model: a damper on the mode
    zeta22 = NOMINAL.d / (2 * math.sqrt((k_h + NOMINAL.k_e) * NOMINAL.m_a))
    zeta2 = (c + NOMINAL.d) / (2 * math.sqrt(((1 - p.lambda_v) * k_h + NOMINAL.k_e) * NOMINAL.m_a))
    margins = [(f"k_e x{f:g}", *loop(p, f * NOMINAL.k_e, NOMINAL.tau, h)) for f in (0.5, 1.0, 2.0)]
    margins += [(f"k_e x2 with {name} = {fmt(value)}", *loop(dataclasses.replace(p, **{name: value}), 2 * NOMINAL.k_e,
                                                             NOMINAL.tau, h))
                for name, value in (("T_f", 0.016), ("lambda_v", 0.5))]
    return [
        "Section 4 shows why eq (22) cannot work on the rig: its velocity term cancels the compression k_h v "
        f"(k_h = {k_h:.4g} N/m = {k_h / NOMINAL.k_e:.0f} k_e), and when it acts d = tau + h/2 = {d * 1e3:g} ms late "
        f"the uncancelled k_h d dv/dt is a lag T = k_h d / k_e = {fmt(T22)} s on the sliding dynamics. No gain "
        "of a reaching law helps, because the lag is in the plant's response to the command, not in the law.",
        "",
        "Structure 2 (`controller.structure = 2`, `controller/integral.py`) changes three things:",
        f"- **Keep only a fraction lambda_v = {p.lambda_v:g} of the velocity term** and let the loop carry the rest "
        "of the compression. With v = F'/k_e (the load spring carries the force), the valve's rate demand r then "
        "gives (1 + (1 - lambda_v) k_h/k_e) F' + lambda_v (k_h/k_e) d F'' = g r, so the demand is scaled by "
        f"g = 1 + (1 - lambda_v) k_h/k_e = {g:.4g} with the controller's nominal k_e, and F' = r behind a lag "
        f"T = lambda_v (k_h/k_e) d / g = {T2 * 1e3:.3g} ms instead of {fmt(T22)} s: the same argument, "
        f"{T22 / T2:.0f} times less lag. The plant is now a velocity source whose gain depends on the real k_e "
        "(x2 stiffer: twice the gain), which the next point corrects.",
        "- **An integral sliding mode**: s = sigma + z, z integrating gamma(sigma) (the constant law with a boundary "
        f"layer, K_sigma = {p.K_sigma:g} N/s, phi = {p.phi:g} N), so s = 0 is the ideal motion "
        "sigma' = -gamma(sigma) itself: there is no reaching phase, s starts at 0 and z moves with every change of "
        f"F_d. The demand r = -gamma(sigma) - K_s s (K_s = {fmt(p.K_s)} 1/s) makes s' = -K_s s + (what the "
        "plant's gain errors add), so a wrong k_e or beta is corrected within about 1/K_s "
        f"= {1e3 / p.K_s:.0f} ms. Within the layer the loop has poles at -K_sigma/phi = {-p.K_sigma / p.phi:g} "
        f"and -K_s = {-p.K_s:g} 1/s (no overshoot in the ideal, so the first crossing of the surface, the "
        "reaching time, comes from the lags: K_sigma is 5 % above eq (16)'s 2000 N/s to centre it in "
        "0.4-0.6 s).",
        f"- **A low-pass on the demand** (T_f = {p.T_f * 1e3:g} ms): above the hydraulic mode the plant is no longer "
        f"a velocity source but the chambers' compliance, {k_h / NOMINAL.k_e + 1:.0f} times more sensitive, and g "
        "would excite the mode.",
        "",
        "Why lambda_v is not 0: on the design model (no valve lag to filter the mode) the velocity term, h/2 late, "
        f"is a damper on the {math.sqrt((k_h + NOMINAL.k_e) / NOMINAL.m_a) / (2 * math.pi):.0f} Hz hydraulic mode: "
        f"it leaves lambda_v k_h (h/2) v = {fmt(c)} N.s/m v uncancelled, which with the plant's d = {fmt(NOMINAL.d)} "
        f"N.s/m raises the mode's damping ratio from {zeta22:.3f} to {zeta2:.2f}. The same lateness that makes eq (22) "
        "slow at full strength damps the mode at a fifth of it. The margins below show both sides: less lambda_v "
        "or T_f, or a thinner layer (more gain K_sigma/phi), and the design model rings; more of them, and the lag "
        "they add costs the phase margin that a stiffer environment (k_e x2, twice the loop gain) needs.",
        "",
        "The linear loop within the layer on the rig (`beyond.loop`: the plant above with the load's mass and "
        "damper, Z = k_e + d s + m_a s^2 in place of k_e, the valve lag and h/2 of the held command) predicts the "
        "margins the runs show: " + "; ".join(f"{name}: crossover {wc:.3g} rad/s, phase margin {round(pm):d} deg"
                                              for name, wc, pm in margins) +
        ". A stiffer load doubles the loop gain, so k_e x2 is where a lag costs most. On the design model the "
        "model's last gain crossing is the hydraulic resonance, above the 167 Hz Nyquist frequency of the 3 ms "
        "step, where a continuous model does not describe the sampled loop: there the margins are measured.",
        ""]


def case_section(run, figures, facts):
    sc, rows, _ = run(CASES)
    body, met = [], {}
    for r in rows:
        p = controller_of(sc, r)
        name, case = structure_of(p), case_of(r, sc.coupling)
        body.append([case, name, *(r.get(m) for m in targets.TARGETS), verdict(r)])
        met.setdefault(name, []).append((case, verdict(r) == "meets all"))
    def label(p):
        return f"eq (22), K_sigma = {fmt(p.K_sigma)} N/s" if p.structure == 1 else f"structure 2 ({DESIGN})"
    runs = [(label(controller_of(sc, r)), run.results(CASES, r)) for r in rows if case_of(r, sc.coupling) == "rig"]
    plots.responses(runs, figures / "beyond.png", "The paper's step test on the rig: eq (22) and structure 2")
    facts["beyond"] = {name: cases for name, cases in met.items()}
    return ["### The cases of the issue", "The paper's step test (F_d 0 -> 1000 N at 5 s, 3 ms, 10 s), the "
            "controller keeping its nominal constants while the plant changes (`hydraulic-vsc sweep "
            f"{CASES}`; `hydraulic-vsc run {DESIGN} --set plant.k_e=150000` runs one). Targets: reaching time "
            "0.4-0.6 s, overshoot < 10 %, e_ss < 10 N, chatter < 1 N.", "",
            table(["case", "controller", *(SHORT[m] for m in targets.TARGETS), "verdict"], body), "",
            "![beyond](figures/beyond.png)", ""]


def range_section(run):
    sc, rows, _ = run(RANGE)
    ratio = hydraulic_stiffness(controller_of(sc)) / NOMINAL.k_e
    body = [[case_of(r, sc.coupling).replace("rig, ", ""), *(r.get(m) for m in targets.TARGETS), verdict(r)]
            for r in rows]
    return ["### How far one set of gains goes", f"The plant changed further, one constant at a time "
            f"(`hydraulic-vsc sweep {RANGE}`; rig, gauss-seidel). The force rate is the valve's flow over the "
            "load's compliance, F' = Q / (V/beta + (A_i^2 + A_o^2)/k_e), and the oil's part V/beta is "
            f"1/{ratio:.0f} of the load's: beta hardly matters, k_e sets the loop gain. A short valve lag (5 ms) "
            "fails where none (the design model) and 15 ms pass, presumably because such a valve adds lag near the "
            "hydraulic mode without filtering it.", "",
            table(["plant", *(SHORT[m] for m in targets.TARGETS), "verdict"], body), ""]


def between_samples(controller, stop=3.0, h=0.003, n=30):
    """(frequency [Hz] of F between the samples, its RMS [N]) over the last second of the design model's step
    response: the plant advanced in n pieces of each held step, where the master sees only the samples."""
    plant, law, F = HydraulicActuator(PlantParameters(), valve_dynamics=False), \
        ForceController(ControllerParameters(**controller)), []
    for k in range(int(round(stop / h))):
        o, F_d = plant.outputs, 1000.0 if k * h >= 0.5 else 0.0
        sample = (o["F"], F_d, o["v"], o["p_i"], o["p_o"])
        plant.set_command(law.command(*sample).u)
        law.advance(h, *sample)
        for _ in range(n):
            plant.advance(h / n)
            F.append(plant.outputs["F"])
    last = np.array(F[-int(round(n / h)):])
    last -= last.mean()
    spectrum = np.abs(np.fft.rfft(last * np.hanning(len(last))))
    return float(np.fft.rfftfreq(len(last), h / n)[1 + np.argmax(spectrum[1:])]), float(last.std())


def margin_section(run):
    sc, rows, _ = run(MARGINS)
    nominal = controller_of(api.load_scenario(DESIGN))
    cells = {}
    for r in rows:
        p = controller_of(sc, r)
        changed = [g for g in GAINS if getattr(p, g) != getattr(nominal, g)]
        key = (changed[0], getattr(p, changed[0])) if changed else ("(rig-targets)", "")
        cells.setdefault(key, {})[case_of(r, sc.coupling)] = "ok" if verdict(r) == "meets all" else \
            verdict(r).replace("misses ", "") + (f" ({fmt(r.get('chattering_rms_N'))} N)"
                                                 if "chatter" in verdict(r) else "")
    cases = list(next(iter(cells.values())))
    design = {k.split(".", 1)[1]: v for k, v in api.load_scenario(DESIGN).parameters.items()
              if k.startswith("controller.")}
    f, rms = between_samples({**design, "lambda_v": 0.0})
    alias = abs(f - round(f * 0.003) / 0.003)
    return ["### Margins", f"One gain of `{DESIGN}` changed at a time (`hydraulic-vsc sweep {MARGINS}`): 'ok' meets "
            "all four targets, otherwise the targets missed (with the chatter).", "",
            table(["changed", "to", *cases], [[k, v, *(c.get(case, "") for case in cases)]
                                               for (k, v), c in cells.items()]), "",
            "The ringing of the design model is faster than the samples show: with lambda_v = 0 the force between "
            f"the 3 ms samples (the plant advanced in 0.1 ms pieces, `beyond.between_samples`) oscillates at "
            f"{f:.0f} Hz ({rms:.0f} N RMS), above the hydraulic mode and the 167 Hz Nyquist frequency; the samples "
            f"show it at {alias:.0f} Hz, its alias, which is what the chatter frequency of a run's metrics reports.", ""]


def monte_carlo_section(run, facts):
    sc = api.load_scenario(MONTE_CARLO)
    out_dir = Path(run.build_dir) / "report" / MONTE_CARLO
    run.say(f"{MONTE_CARLO}: {sc.description}")
    rows, _ = sweep.run(sc, sample=MC_SAMPLES, seed=MC_SEED, out_dir=out_dir, workers=run.workers,
                        build_dir=run.build_dir, progress=run.progress)
    law = {}
    for r in rows:
        law.setdefault(structure_of(controller_of(sc, r)), []).append(r)
    lines, shares = [], {}
    for name, rs in law.items():
        ok = [r for r in rs if r["status"] == "ok" and not targets.missed(r)]
        shares[name] = (len(ok), len(rs))
        worst = {m: max((r.get(m) for r in rs if r.get(m) is not None), default=None) for m in targets.TARGETS}
        lines.append([name, f"{len(ok)} of {len(rs)}", *(worst[m] for m in targets.TARGETS)])
    facts["monte_carlo"] = shares
    spec = ", ".join(f"{k.split('.')[1]} {v['type']} in [{fmt(v['low'])}, {fmt(v['high'])}]"
                     for k, v in sc.distributions.items())
    return ["### Monte Carlo", f"{MC_SAMPLES} draws (seed {MC_SEED}) of the plant, the same draws for both "
            f"controllers: {spec} (units N/m, Pa, s; the corners of the issue's table and everything between, "
            f"combinations included); `hydraulic-vsc sweep {MONTE_CARLO} --sample {MC_SAMPLES}`.", "",
            table(["controller", "meet all four", *(f"worst {SHORT[m]}" for m in targets.TARGETS)], lines), ""]


def fault_run(run, name, sc, onset, point, rig):
    """(metrics row, [fault peak, recovery] or None) of structure 2 in the fault scenario `sc`, on the design
    model as section 8 has it or on the rig."""
    model = "rig" if rig else "design"
    rows, path = sweep.run(dataclasses.replace(sc, sweep=[{**point, "plant.valve_dynamics": rig}]), workers=1,
                           build_dir=run.build_dir, out_dir=Path(run.build_dir) / "report" / "beyond-faults" / model
                           / name)
    return rows[0], after(path.parent / rows[0]["file"], onset)


def after(file, onset):
    if onset is None:
        return None
    res = api.read_csv(file)
    f = metrics.after_fault(res.time, res["plant.F"], res["controller.F_d"], onset)
    return [f["fault_peak_N"], f["recovery_time_s"]]


def fault_section(run):
    point = {k: v for k, v in api.load_scenario(DESIGN).parameters.items() if k.startswith("controller.")}
    design, rig = [], []
    for name in FAULTS:
        sc, eq22, path = run(f"faults/{name}")
        onset = min((e["time"] for e in sc.events), default=None)
        constant = next(e for e in eq22 if e.get("controller.reaching_law") == 1)
        for rows, on_rig in ((design, False), (rig, True)):
            r, fault = fault_run(run, name, sc, onset, point, on_rig)
            rows.append([name, r.get("reaching_time_s"), r.get("overshoot_pct"), *(fault or ["-", "-"]),
                         r.get("steady_state_error_N"), r.get("chattering_rms_N")])
        design[-1] += [*(after(path.parent / constant["file"], onset) or ["-", "-"]),
                       constant.get("steady_state_error_N")]
    head = ["fault", "T_r [s]", "overshoot [%]", "peak [N]", "recovery [s]", "e_ss [N]", "chatter [N]"]
    plain = metrics.of_results(api.run("faults/valve-saturation", build_dir=run.build_dir,
                                       set={**point, "plant.valve_dynamics": True, "controller.K_s": 0.0}))

    def off(rows):
        return ", ".join(f"{r[0]} (e_ss {fmt(r[5])} N, chatter {fmt(r[6])} N)" for r in rows
                         if (r[5] or 0) > 10 or r[4] is None) or "nowhere"
    return ["### Faults of the rig", "The faults of section 8 (RigSensor between plant and controller, F_d step "
            f"at 0.5 s, fault at 2.5 s) with structure 2 and `{DESIGN}`'s gains, first on the design model as in "
            "section 8, beside the constant law of eq (22) from there, then on the rig (valve lag 35 ms), where "
            "eq (22) misses the targets even without a fault (the cases above). 'recovery': back within 5 % of the step for good (0: never left; "
            "'never': still outside at 5 s). The force and velocity noise go through RigSensor.", "",
            "**Design model**", "", table([*head, "eq (22) peak [N]", "eq (22) recovery [s]", "eq (22) e_ss [N]"],
                                          design), "", "**Rig**", "", table(head, rig), "",
            f"Where structure 2 ends more than 10 N off (e_ss) or outside 5 % of the step: on the design model "
            f"{off(design)}; on the rig {off(rig)}. A spool limited to 2 um, which the controller cannot see (its "
            "own u_max is not reached), lets s wind up: the same run on the rig with K_s = 0 overshoots by "
            f"{fmt(plain['overshoot_pct'])} % (e_ss {fmt(plain['steady_state_error_N'])} N). A load five times "
            "stiffer is beyond the range above (x2.5). A third of beta passes on the rig but not on the design "
            "model, presumably through the hydraulic mode, which the valve lag filters on the rig: its frequency "
            "falls by sqrt(3) and the damping that lambda_v gives it by 3. Velocity noise, eq (22)'s weak point, reaches structure 2's valve through lambda_v, a fifth of "
            "eq (22)'s velocity term.", ""]


def section(run, figures, facts):
    p = controller_of(api.load_scenario(DESIGN))
    return (["## 9. Beyond the paper: a controller that meets the targets on the rig (issue 11)",
             *design_text(p, 0.003)] + case_section(run, figures, facts) + range_section(run) +
            margin_section(run) +
            monte_carlo_section(run, facts) + fault_section(run))


def summary_line(facts):
    cases = facts.get("beyond", {})
    if not cases:
        return []
    mine, theirs = cases.get("structure 2", []), cases.get("eq (22)", [])
    failed = [c for c, ok in mine if not ok]
    mc = facts.get("monte_carlo", {})
    return [f"- Beyond the paper (section 9): structure 2 (`{DESIGN}`) meets all four targets (reaching time "
            f"0.4-0.6 s, overshoot < 10 %, e_ss < 10 N, chatter < 1 N) in {len(mine) - len(failed)} of {len(mine)} "
            "cases of issue 11's table" + (f" (not: {'; '.join(failed)})" if failed else "") +
            f", eq (22) in {sum(ok for _, ok in theirs)} of {len(theirs)}; Monte Carlo over k_e, beta, tau: " +
            ", ".join(f"{name} {n} of {total}" for name, (n, total) in mc.items()) + "."]
