"""Section 8 of the report: the faults of the rig (scenarios/faults/), the three laws' metrics, peaks and
recoveries, and a figure."""
import numpy as np

from . import metrics, plots
from .reporting import LAWS, controller_of, fmt, table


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
    out = ["## 8. Faults of the rig",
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

    out += fault_evidence(run, by)
    lost = [name for name in FAULTS if any(by[name, law][1] and by[name, law][1]["recovery_time_s"] is None
                                           for law in LAWS.values())]
    facts["faults"] = (len(FAULTS) - 1, lost)
    return out


def fault_evidence(run, by):
    """The paragraph on what the fault runs show; by: {(fault, law): (row, its after_fault metrics)}."""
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
    return ["What the runs show:",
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
