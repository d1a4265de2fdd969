"""Section 10 of the report, beyond the paper: the controller's structure 3 (an estimate of the load stiffness
and a reference model) on the rig. Its design and numbers (adaptive_design), section 9's cases, the goals it
was built for measured by Monte Carlo sweeps, loads that change during a run, the faults of section 8, the noise
floor and the phase margins."""
import dataclasses
from pathlib import Path

import numpy as np

from .. import api, sweep
from . import adaptive_design, metrics, plots, targets
from .adaptive_design import CORNERS, NOMINAL
from .beyond import fault_run, verdict
from .report_faults import FAULTS
from .reporting import SHORT, controller_of, fmt, table

DESIGN = "rig-adaptive"
MC = (("robustness-rig-adaptive", None), ("robustness-rig-adaptive-noise", None),
      ("robustness-rig-adaptive", "jacobi"), ("robustness-rig-adaptive-noise", "jacobi"),
      ("robustness-wide-adaptive", None), ("robustness-wide-adaptive-noise", None))
MC_SAMPLES, MC_SEED = 100, 0
CASES = (("rig", {}, None), ("rig, jacobi", {}, "jacobi"), ("rig, k_e x0.5", {"plant.k_e": 37.5e3}, None),
         ("rig, k_e x2", {"plant.k_e": 150e3}, None), ("rig, k_e x3", {"plant.k_e": 225e3}, None),
         ("rig, beta x0.7", {"plant.beta": 0.7 * 689e6}, None), ("rig, tau 25 ms", {"plant.tau": 0.025}, None),
         ("rig, tau 50 ms", {"plant.tau": 0.05}, None), ("design model", {"plant.valve_dynamics": False}, None),
         ("design model, jacobi", {"plant.valve_dynamics": False}, "jacobi"))
CHANGE_AT, CHANGE_STOP, BAND = 7.5, 12.0, 10.0   # [s], [s], [N]: the load changes with F_d = 1000 N held
NOISE = {"sensor.noise_F": adaptive_design.NOISE_F, "sensor.noise_v": adaptive_design.NOISE_V}


def _out(run, *parts):
    return Path(run.build_dir) / "report" / "adaptive" / Path(*parts)


def case_section(run, facts):
    body, met = [], []
    for name, s, coupling in CASES:
        v = {**metrics.of_results(api.run(DESIGN, set=s, coupling=coupling, build_dir=run.build_dir)),
             "status": "ok"}
        body.append([name, *(v.get(m) for m in targets.TARGETS), v.get("band_time_s"), verdict(v)])
        met.append((name, verdict(v) == "meets all"))
    facts["adaptive_cases"] = met
    return ["### The cases of section 9", f"`hydraulic-vsc run {DESIGN}` with the plant changed as in section 9 "
            "(the controller keeping its nominal constants; the estimate starts at the nominal k_e).", "",
            table(["case", *(SHORT[m] for m in targets.TARGETS), SHORT["band_time_s"], "verdict"], body), ""]


def monte_carlo(run, facts):
    """The Monte Carlo rows: the share meeting all four, the chatter's distribution."""
    rows_out, shares = [], {}
    for name, coupling in MC:
        sc = api.load_scenario(name)
        label = name + (", jacobi" if coupling else "")
        run.say(f"{label}: {sc.description}")
        rows, _ = sweep.run(sc, vary={"coupling": [coupling]} if coupling else None, sample=MC_SAMPLES,
                            seed=MC_SEED, out_dir=_out(run, label.replace(", ", "-")), workers=run.workers,
                            build_dir=run.build_dir, progress=run.progress)
        ok = [r for r in rows if r["status"] == "ok" and not targets.missed(r)]
        chatter = np.array([r.get("chattering_rms_N") if r.get("chattering_rms_N") is not None else np.inf
                            for r in rows])
        missed = {}
        for r in rows:
            for m in (targets.missed(r) if r["status"] == "ok" else ["run"]):
                missed[SHORT.get(m, m)] = missed.get(SHORT.get(m, m), 0) + 1
        shares[label] = (len(ok), len(rows), float(np.median(chatter)), float(np.mean(chatter < 0.5)))
        rows_out.append([f"`{label}`", f"{len(ok)} of {len(rows)}", np.median(chatter), np.percentile(chatter, 90),
                         np.max(chatter), f"{100 * np.mean(chatter < 0.5):.0f} %",
                         ", ".join(f"{k} {n}" for k, n in missed.items()) or "-"])
    facts["adaptive_mc"] = shares
    return rows_out


def recovery(res, at=CHANGE_AT):
    """The time [s] after `at` until F stays within BAND of F_d for good; None if it is outside at the end."""
    t, F, F_d = res.time, res["plant.F"], res["controller.F_d"]
    off = np.flatnonzero((t >= at) & (np.abs(F - F_d) > BAND))
    if len(off) and off[-1] == len(t) - 1:
        return None
    return float(t[off[-1]] - at) if len(off) else 0.0


def change_run(run, factor, plant=None, noise=False):
    sc = api.load_scenario("robustness-rig-adaptive-noise" if noise else DESIGN)
    k_e = (plant or {}).get("plant.k_e", NOMINAL.k_e)
    sc = dataclasses.replace(sc, stop_time=CHANGE_STOP, events=[{"time": CHANGE_AT, "set": {"plant.k_e": factor * k_e}}])
    return api.run(sc, set={**(plant or {}), **(NOISE if noise else {})}, build_dir=run.build_dir)


def change_section(run, figures, facts):
    nominal, shown = [], []
    for factor in (5.0, 0.2):
        for noise in (False, True):
            res = change_run(run, factor, noise=noise)
            nominal.append([f"x{factor:g}", "5 N, 1 mm/s" if noise else "none", recovery(res),
                            res["controller.k_e_hat"][-1] / (factor * NOMINAL.k_e)])
            if not noise:
                shown.append((f"load x{factor:g} at {CHANGE_AT:g} s", res))
    corners = []
    for k, tau in CORNERS:
        for b in (0.33, 1.0):
            plant = {"plant.k_e": k * NOMINAL.k_e, "plant.beta": b * NOMINAL.beta, "plant.tau": tau}
            corners.append([f"k_e x{k:g}, beta x{b:g}, tau {tau * 1e3:g} ms",
                            *(recovery(change_run(run, f, plant)) for f in (5.0, 0.2))])
    plots.estimate(shown, figures / "adaptive-change.png", CHANGE_AT,
                   "Structure 3: the load changes at 7.5 s with F_d = 1000 N held (rig)")
    worst = [max((r[i] if r[i] is not None else np.inf) for r in corners) for i in (1, 2)]
    facts["adaptive_change"] = ([r[2] for r in nominal], worst)
    return ["### Loads that change", f"F_d = 1000 N from 5 s; at {CHANGE_AT:g} s the load's k_e is multiplied by "
            f"5 or 0.2 (`{DESIGN}` with an event, {CHANGE_STOP:g} s). 'back' is the time until F stays within "
            f"{BAND:g} N of F_d for good ('never': outside at the end); the last column the estimate over the new "
            "k_e at the end.", "",
            table(["change", "noise", "back [s]", "k_e_hat / k_e"], nominal), "",
            "![adaptive-change](figures/adaptive-change.png)", "",
            "The same at the corners of `robustness-rig`'s range (no noise):", "",
            table(["plant", "back after x5 [s]", "back after x0.2 [s]"], corners), ""]


def fault_section(run):
    point = {k: v for k, v in api.load_scenario(DESIGN).parameters.items() if k.startswith("controller.")}
    body = []
    for name in FAULTS:
        sc = api.load_scenario(f"faults/{name}")
        onset = min((e["time"] for e in sc.events), default=None)
        r, fault = fault_run(run, name, sc, onset, point, True)
        body.append([name, r.get("reaching_time_s"), r.get("overshoot_pct"), *(fault or ["-", "-"]),
                     r.get("steady_state_error_N"), r.get("chattering_rms_N")])
    return ["### Faults of the rig", "Section 8's faults on the rig (RigSensor between plant and controller, "
            f"F_d step at 0.5 s, fault at 2.5 s) with structure 3 and `{DESIGN}`'s gains, as section 9's rig "
            "table has them for structure 2.", "",
            table(["fault", "T_r [s]", "overshoot [%]", "peak [N]", "recovery [s]", "e_ss [N]", "chatter [N]"],
                  body), ""]


GOALS = ("`robustness-rig` draws, no noise, gauss-seidel: >= 98 of 100 meet all four",
         "the same draws with 5 N / 1 mm/s noise: >= 95 of 100",
         "the same two under jacobi: >= 95 of 100 each",
         "wide range k_e x0.3-3, beta x0.33-1.3, tau 10-100 ms, with and without noise: >= 90 of 100 each",
         "chatter with noise on the `robustness-rig` draws: < 0.5 N in >= 90 % of draws",
         "load x5 or x0.2 at 7.5 s, F_d = 1000 N held, nominal rig: within 10 N for good in <= 1 s, both "
         "directions, with noise too",
         "the same over the corners of the `robustness-rig` range: <= 1.5 s after x5, <= 2.5 s after x0.2",
         "the design model (tau = 0), gauss-seidel, no noise: meets all")


def goal_rows(facts):
    """[goal, measured, met] for each of GOALS from the facts the sections gathered."""
    mc, cases = facts["adaptive_mc"], dict(facts["adaptive_cases"])
    share = {k: v[0] for k, v in mc.items()}
    nominal, (worst5, worst02) = facts["adaptive_change"]

    def of(*names, need):
        return [" / ".join(f"{share[n]} of {mc[n][1]}" for n in names), all(share[n] >= need for n in names)]
    noise = mc["robustness-rig-adaptive-noise"]
    backs = [b if b is not None else np.inf for b in nominal]
    return [[GOALS[0], *of("robustness-rig-adaptive", need=98)],
            [GOALS[1], *of("robustness-rig-adaptive-noise", need=95)],
            [GOALS[2], *of("robustness-rig-adaptive, jacobi", "robustness-rig-adaptive-noise, jacobi", need=95)],
            [GOALS[3], *of("robustness-wide-adaptive", "robustness-wide-adaptive-noise", need=90)],
            [GOALS[4], f"median {fmt(noise[2])} N, {100 * noise[3]:.0f} % below 0.5 N", noise[3] >= 0.9],
            [GOALS[5], ", ".join(seconds(b) for b in backs) + " (x5, x5 noisy, x0.2, x0.2 noisy)",
             max(backs) <= 1.0],
            [GOALS[6], f"worst {seconds(worst5)} after x5, {seconds(worst02)} after x0.2",
             worst5 <= 1.5 and worst02 <= 2.5],
            [GOALS[7], verdict_of(cases.get("design model")), bool(cases.get("design model"))]]


def seconds(value):
    return "never" if value == np.inf else f"{fmt(value)} s"


def verdict_of(ok):
    return "meets all" if ok else "misses"


def noise_text(p, facts, h=0.003):
    lag = NOMINAL.tau + p.n_f * p.T_f + h / 2
    force, velocity = adaptive_design.noise_floor(p, h, lag)
    p2 = controller_of(api.load_scenario("rig-targets"))
    force2, _ = adaptive_design.noise_floor(p2, h, lag)
    measured = facts["adaptive_mc"]["robustness-rig-adaptive-noise"][2]
    c1, _ = adaptive_design.feedback(p)
    return ["### The noise floor", "What 5 N of white force noise at 3 ms must do to the force through a feedback "
            f"of this bandwidth, worked by hand (`adaptive_design.noise_floor`): with g right the plant is F' = r "
            f"behind the lag d = tau + n_f T_f + h/2 = {lag * 1e3:.1f} ms, the noise n reaches F through "
            "T = (c1 s + c0)/(s^2 + c1 s + c0), and above the crossover |T|^2 ~ c1^2/(w^2 (1 + d^2 w^2)). The chatter "
            f"metric keeps what lies above {metrics.CUTOFF_HZ:g} Hz (w0 = 2 pi {metrics.CUTOFF_HZ:g} Hz): "
            "RMS = sigma_n c1 sqrt((h/pi) [1/w0 - d (pi/2 - atan(d w0))]) = "
            f"{fmt(force)} N with c1 = {c1:.3g} 1/s, and {fmt(force2)} N with structure 2's c1. The velocity noise "
            f"through lambda_v adds {fmt(velocity)} N (a force rate lambda_v k_e v_n against the load's compliance). "
            f"Measured on the `robustness-rig-adaptive-noise` draws: median {fmt(measured)} N (the estimate, the "
            "lead and the varying plant move it about the hand figure).", ""]


def margin_text(p):
    rows = adaptive_design.margins(p, 0.003)
    return ["### Phase margins", "The linear loop within the layer (section 9's `beyond_loop.loop`, the load's mass "
            "and damper included) with the estimate converged, so g holds the plant's k_e: "
            + "; ".join(f"{name}: crossover {wc:.3g} rad/s, phase margin {round(pm):d} deg" for name, wc, pm in rows)
            + ". The crossover stays put across the stiffness range (it moved by a factor of two with k_e in "
            "structure 2); the valve lag is what takes the margin.", ""]


def section(run, figures, facts):
    p = controller_of(api.load_scenario(DESIGN))
    p2 = controller_of(api.load_scenario("rig-targets"))
    design = adaptive_design.design_text(p, p2, 0.003)
    cases = case_section(run, facts)
    mc_rows = monte_carlo(run, facts)
    change = change_section(run, figures, facts)
    goals = goal_rows(facts)
    facts["adaptive_goals"] = goals
    return (["## 10. Beyond the paper: a controller for real rigs, with an estimate of the load stiffness",
             *design] + cases +
            ["### Goals", "The goals structure 3 was built for, each measured here (Monte Carlo: "
             f"`hydraulic-vsc sweep NAME --sample {MC_SAMPLES}`, seed {MC_SEED}, the draws of section 9's "
             "`robustness-rig` for the first four rows; the wide range k_e uniform x0.3-3, beta x0.33-1.3, tau "
             "10-100 ms; noise: RigSensor's 5 N and 1 mm/s from t = 0, the controller integrating the noisy "
             "velocity).", "",
             table(["goal", "measured", "met"], [[g, m, "met" if ok else "not met"] for g, m, ok in goals]), "",
             table(["draws", "meet all four", "median chatter [N]", "90th pct chatter [N]", "worst chatter [N]",
                    "chatter < 0.5 N", "targets missed (runs)"], mc_rows), ""] +
            change + fault_section(run) + noise_text(p, facts) + margin_text(p) + limits_text())


def limits_text():
    return ["### Limits", "- A long valve lag: the lead T_ff is one figure for the whole range. Above about 85 ms "
            "what it leaves is the feedback's to correct, and the feedback is slow by design: the wide-range "
            "misses above are such lags with the stiffest loads (F_d crossed late) "
            "or the softest (overshoot over 10 %). A stiff load is also where the estimate comes last "
            "(x_min of motion is a larger share of its travel), and until it does g holds the nominal k_e, too "
            "much gain for it.",
            "- The integrated velocity drifts with a velocity offset; the fit uses it only while the piston moves "
            "and takes the offset into its intercept, so a drift during the rest costs nothing, but an offset "
            "comparable to the motion's velocity would. A position input (`x_input`) has no such drift.",
            "- A sudden softening drops the memory; the new fit starts on the transient that follows, where the "
            "load's mass term m_a a (800 N on 12 kg as the spring lets go) is not small beside F. The "
            "acceleration regressor (`fit_mass`) takes that term; where x, v and a do not separate, the fit falls "
            "back to x and v. On a ringing transient the residual can pass e_reset several times, and each time "
            "the memory restarts: the estimate is then learnt on the last part of the transient only.",
            "- A stiffening's first estimate, F over the old line's force at the same position, assumes the load "
            "stiffened about its old rest position x_e; a load whose rest position moves too (a new contact) gets a "
            "first estimate off by the shift, which the fit corrects once it has its x_min of motion.",
            "- The slowest recoveries after a load change are at the long-lag corners (the corners' table): the "
            "way back is fed forward with the one lead T_ff, and what a 70 ms lag leaves rings at the loop's "
            "crossover with the phase margins above.", ""]


def summary_line(facts):
    goals = facts.get("adaptive_goals")
    if not goals:
        return []
    met = [g for g, _, ok in goals if ok]
    missed = [f"{g} (measured: {m})" for g, m, ok in goals if not ok]
    return [f"- Beyond the paper (section 10): structure 3 (`{DESIGN}`, an on-line estimate of the load stiffness "
            f"and a reference model) meets {len(met)} of {len(goals)} goals for real rigs (section 10's table), "
            "among them every case of section 9 that structure 2 meets" + (("; not: " + "; ".join(missed))
                                                                            if missed else "") + "."]
