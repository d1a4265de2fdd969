"""Figures like the paper's, as PNG: F and sigma against time for the runs of a sweep (Figs. 2, 4, 6), and the
control components u_c, u_n, u of one run (Figs. 3, 5, 7). matplotlib is imported only when a figure is drawn."""
from pathlib import Path

from ..files import atomic_open
from ..master import CosimError
from .metrics import SIGNALS, force_column, step_index

STYLES = ("-", "--", "-.", ":")     # the paper's solid, dashed, dash-dotted lines
LEAD = 0.5                          # s of the run shown before the reference step


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _view(results):
    """(index from which a figure shows a run: LEAD seconds before the reference step, if it has one; the
    force column), or a one-line CosimError if F_d or a force in N is missing."""
    if SIGNALS["F_d"] not in results.columns:
        raise CosimError(f"a figure needs the column {SIGNALS['F_d']} (and the force, plant.F or controller.F)")
    force = force_column(results)
    t = results.time
    try:
        t_start = t[step_index(results[SIGNALS["F_d"]])] - LEAD
    except CosimError:   # no reference step: the whole run
        return 0, force
    return int((t < t_start).sum()), force


def _force_lines(ax, runs, lw, lw_reference):
    """F of each run [(label, Results)], in the paper's line styles, and F_d of the first; returns, per run,
    (time, F, F_d) from the index the figure shows, for further lines."""
    shown = []
    for i, (label, res) in enumerate(runs):
        k, force = _view(res)
        t, F, F_d = res.time[k:], res[force][k:], res[SIGNALS["F_d"]][k:]
        ax.plot(t, F, STYLES[i % len(STYLES)], label=label, lw=lw)
        if i == 0:
            ax.plot(t, F_d, color="0.5", lw=lw_reference, label="F_d")
        shown.append((t, F, F_d))
    return shown


def _save(fig, path, plt):
    path = Path(path)
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    return path


def responses(runs, path, title=""):
    """F (with F_d) and sigma against time, one line per run; runs: [(label, Results)]."""
    plt = _pyplot()
    fig, (ax_f, ax_s) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 6.0))
    for i, ((label, _), (t, F, F_d)) in enumerate(zip(runs, _force_lines(ax_f, runs, 1.2, 0.8))):
        ax_s.plot(t, F - F_d, STYLES[i % len(STYLES)], label=label, lw=1.2)
    ax_s.axhline(0.0, color="0.5", lw=0.6)
    return _two_panels(fig, plt, path, title, (ax_f, "force F [N]"), (ax_s, "sliding variable sigma = F - F_d [N]"))


def estimate(runs, path, at, title=""):
    """F (with F_d) and structure 3's stiffness estimate k_e_hat against time from a second before `at` [s];
    runs: [(label, Results)]."""
    plt = _pyplot()
    fig, (ax_f, ax_k) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 6.0))
    for i, (label, res) in enumerate(runs):
        t = res.time
        shown = t >= at - 1.0
        ax_f.plot(t[shown], res["plant.F"][shown], STYLES[i % len(STYLES)], label=label, lw=1.2)
        ax_k.semilogy(t[shown], res["controller.k_e_hat"][shown], STYLES[i % len(STYLES)], label=label, lw=1.2)
    ax_f.plot(t[shown], res["controller.F_d"][shown], "k:", lw=0.8, label="F_d")
    return _two_panels(fig, plt, path, title, (ax_f, "force F [N]"), (ax_k, "estimate k_e_hat [N/m]"))


def _two_panels(fig, plt, path, title, top, bottom):
    """Label, grid, title and save a figure of two panels over time, top (axes, y label) with the legend."""
    (ax_top, top_label), (ax_bottom, bottom_label) = top, bottom
    ax_top.set_ylabel(top_label)
    ax_bottom.set_ylabel(bottom_label)
    ax_bottom.set_xlabel("time t [s]")
    ax_top.legend(fontsize=8)
    for ax in (ax_top, ax_bottom):
        ax.grid(alpha=0.3)
    ax_top.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, plt)


def panels(groups, path, title="", columns=3):
    """F (with F_d) against time in a grid of panels, one per group: groups [(panel title, [(label, Results)])]."""
    plt = _pyplot()
    rows = -(-len(groups) // columns)
    fig, axes = plt.subplots(rows, columns, sharex=True, figsize=(3.2 * columns, 2.3 * rows), squeeze=False)
    for ax, (name, runs) in zip(axes.flat, groups):
        _force_lines(ax, runs, 1.0, 0.7)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(groups):]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("F [N]", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]", fontsize=8)
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, plt)


def components(results, path, title=""):
    """F with F_d, and the command's parts u_c (velocity term), u_n (reaching term) and u against time."""
    names = [("controller.u_c", "u_c"), ("controller.u_n", "u_n"), (SIGNALS["u"], "u")]
    present = [(c, label) for c, label in names if c in results.columns]
    if not present:
        raise CosimError(f"--components draws the command's parts: the run has none of "
                         f"{', '.join(c for c, _ in names)} (a sweep keeps them with --keep all or --keep NAME,...)")
    k, force = _view(results)   # its one-line refusals before any figure is made
    plt = _pyplot()
    fig, axes = plt.subplots(1 + len(present), 1, sharex=True, figsize=(7.5, 2.0 + 1.6 * len(present)))
    t = results.time[k:]
    axes[0].plot(t, results[force][k:], lw=1.2, label="F")
    axes[0].plot(t, results[SIGNALS["F_d"]][k:], color="0.5", lw=0.8, label="F_d")
    axes[0].set_ylabel("F [N]")
    axes[0].legend(fontsize=8)
    for ax, (column, label) in zip(axes[1:], present):
        ax.plot(t, results[column][k:], lw=0.9)
        ax.set_ylabel(f"{label} [1]")
    axes[-1].set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, plt)


def convergence(series, path, title=""):
    """Reaching time against exchange step, one line per law, each with its formula as a dotted level.

    series: [(label, steps [s], reaching times [s], formula value [s])].
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for i, (label, steps, times, formula) in enumerate(series):
        line, = ax.semilogx([h * 1e3 for h in steps], times, "o-", label=label)
        ax.axhline(formula, color=line.get_color(), ls=":", lw=1.0)
    ax.set_xlabel("exchange step h [ms]")
    ax.set_ylabel("reaching time T_r [s] (dotted: eqs 16, 18, 20)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, plt)
