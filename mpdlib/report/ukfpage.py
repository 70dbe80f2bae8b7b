"""Figures, tables and phrases of the ``ukf-vs-ekf`` chapter, from :mod:`mpdlib.analysis.filtercompare`'s data.

The figures take the grid's results (``{(plant, telemetry, filter, seed):
StudyResult}``); the tables take the statistics of
:func:`~mpdlib.analysis.filtercompare.compare` and the times per step of
:func:`~mpdlib.analysis.filtercompare.replay_cases`. Everything is in the
tables' edge units (bar, s).
"""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib.analysis.filtercompare import FILTERS, PLANTS, TELEMETRY
from mpdlib.report.tables import markdown_table
from mpdlib.report.plotting import styled

STAT_LABELS = [("bhp_rmse_bar", "BHP RMSE, whole run"), ("bhp_rmse_after300_bar", "BHP RMSE after 300 s"),
               ("bhp_max_low_flow_bar", "max BHP error, q < 400"),
               ("bhp_max_high_flow_bar", "max BHP error, q ≥ 400"),
               ("fqref_est_final_bar", "final friction @1000 l/min"), ("fqref_std_final_bar", "its σ")]
"""The statistics of the per-filter table and their column headers."""
PAIRED_KEYS = ("bhp_rmse_bar", "bhp_rmse_after300_bar", "bhp_max_low_flow_bar", "bhp_max_high_flow_bar",
               "fqref_est_final_bar")
"""The paired differences of the paired table, in its column order."""


def msd(s, nd=3):
    """``"mean ± sd"`` of a ``{"mean", "sd"}`` dict with ``nd`` decimals, "—" when there was no sample."""
    return "—" if s["mean"] is None else f"{s['mean']:.{nd}f} ± {s['sd']:.{nd}f}"


def pm(s, nd=3):
    """A signed ``"+mean ± sd bar"`` of a paired difference, or why there is none."""
    return "— (no samples in this band)" if s["mean"] is None else f"{s['mean']:+.{nd}f} ± {s['sd']:.{nd}f} bar"


def _cases():
    return [(pl, tl) for pl in PLANTS for tl in TELEMETRY]


@styled
def _grid_figure(results, seed, draw, ylabel):
    fig, axes = plt.subplots(2, 2, figsize=(10, 5.6), sharex=True)
    for i, pl in enumerate(PLANTS):
        for j, tl in enumerate(TELEMETRY):
            ax = axes[i, j]
            draw(ax, {fk: results[pl, tl, fk, seed].table for fk in FILTERS})
            ax.set_title(f"{PLANTS[pl]}, {tl} BHP", fontsize=9)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(ylabel)
            if i == 1:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig


def bhp_error_figure(results, seed, warmup_s=300.0):
    """BHP error of both filters on one seed, per plant and telemetry; y range from the EKF's 99.5th percentile."""
    def draw(ax, tabs):
        for fk, style in (("ekf", dict(color="tab:blue", lw=1.2)), ("ukf", dict(color="tab:red", lw=1.0, ls="--"))):
            ax.plot(tabs[fk]["t_s"], tabs[fk]["bhp_est_bar"] - tabs[fk]["bhp_true_bar"], label=FILTERS[fk], **style)
        tab = tabs["ekf"]
        after = tab["t_s"] >= min(warmup_s, tab["t_s"][-1])
        lim = np.nanpercentile(np.abs(tab["bhp_est_bar"] - tab["bhp_true_bar"])[after], 99.5)
        ax.set_ylim(-1.6 * lim, 1.6 * lim)
    return _grid_figure(results, seed, draw, "BHP error [bar]")


def friction_figure(results, seed):
    """Friction at 1000 l/min of both filters on one seed with their ±2σ bands, and the truth where there is one."""
    def draw(ax, tabs):
        for fk, c, ls in (("ekf", "tab:blue", "-"), ("ukf", "tab:red", "--")):
            tab = tabs[fk]
            t, f, sd = tab["t_s"], tab["fqref_est_bar"], tab["fqref_std_bar"]
            ax.plot(t, f, color=c, ls=ls, lw=1.1, label=FILTERS[fk])
            ax.fill_between(t, f - 2 * sd, f + 2 * sd, color=c, alpha=0.12, lw=0)
        if np.isfinite(tab["fqref_true_bar"]).any():
            ax.plot(t, tab["fqref_true_bar"], color="k", lw=1.0, label="truth")
        f_all = np.r_[[tabs[fk]["fqref_est_bar"] for fk in FILTERS]].ravel()
        lo, hi = np.nanmin(f_all), np.nanmax(f_all)
        ax.set_ylim(lo - 0.15 * (hi - lo) - 0.1, hi + 0.15 * (hi - lo) + 0.1)
    return _grid_figure(results, seed, draw, "friction @1000 l/min [bar]")


@styled
def gap_figure(t, gap, floor_pa=1e-9):
    """``|g P_{h rho}| / sigma(p_out)`` per case on a log scale (``gap`` from ``linearisation_gap``).

    ``|g P_{h rho}|`` is drawn no lower than ``floor_pa`` (where it is zero).
    """
    fig, ax = plt.subplots(figsize=(8, 3.4))
    floor = floor_pa / gap["sigma_pout"]
    for (pl, tl), c, ls in zip(_cases(), ["tab:blue", "tab:orange"] * 2, ["-", "-", "--", "--"]):
        ax.semilogy(t, np.maximum(gap["ratio"][pl, tl], floor), color=c, ls=ls, lw=1.2 if ls == "-" else 1.0,
                    label=f"{PLANTS[pl]}, {tl} BHP")
    ax.axhline(1.0, color="k", ls=":", lw=1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|g·P_hρ| / σ(p_out)")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def filter_table(per_filter, timing):
    """Markdown: mean ± sd over the seeds of :data:`STAT_LABELS` per case and filter, and µs per step."""
    rows = [[f"{PLANTS[pl]}, {tl}", FILTERS[fk]] + [msd(per_filter[fk][f"{pl}-{tl}"][k]) for k, _ in STAT_LABELS]
            + [f"{1e6 * timing[pl, tl, fk]:.0f}"] for pl, tl in _cases() for fk in FILTERS]
    return markdown_table(["case", "filter"] + [lab for _, lab in STAT_LABELS] + ["µs / step"], rows)


def paired_table(paired, timing, n_seeds):
    """Markdown: the paired differences UKF - EKF per case, the seeds the UKF wins, its relative time."""
    rows = [[f"{PLANTS[pl]}, {tl}"] + [msd(paired[f"{pl}-{tl}"][k], 4) for k in PAIRED_KEYS]
            + [f"{paired[f'{pl}-{tl}']['ukf_better_after300_seeds']} of {n_seeds}",
               f"{timing[pl, tl, 'ukf'] / timing[pl, tl, 'ekf']:.1f}×"] for pl, tl in _cases()]
    return markdown_table(["case", "Δ BHP RMSE", "Δ RMSE after 300 s", "Δ max, q < 400", "Δ max, q ≥ 400",
                           "Δ final friction", "UKF better after 300 s", "UKF time / EKF time"], rows)


def case_names(cases, paired, rel, key="bhp_rmse_after300_bar"):
    """The cases in words, each with its paired difference and that relative to the EKF's mean ("none" if none)."""
    out = []
    for c in cases:
        pl, tl = c.split("-")
        out.append(f"{PLANTS[pl]} with {tl} BHP ({paired[c][key]['mean']:+.4f} bar, {100 * rel[c]:+.1f} % of the "
                   f"EKF's RMSE)")
    return "; ".join(out) or "none"


def cost_text(timing, slow=None):
    """The UKF's cost against the EKF's, per step: the range over the cases, their mean (``slow``, default computed)
    and the design model's continuous case in µs, each number labelled with what it is of."""
    ratios = [timing[pl, tl, "ukf"] / timing[pl, tl, "ekf"] for pl, tl in _cases()]
    slow = float(np.mean(ratios)) if slow is None else slow
    pl, tl = _cases()[0]
    u, e = 1e6 * timing[pl, tl, "ukf"], 1e6 * timing[pl, tl, "ekf"]
    return (f"The UKF costs {min(ratios):.1f}–{max(ratios):.1f}× the EKF's time per step in these runs "
            f"({slow:.1f}× on average over the {len(ratios)} cases; on the {PLANTS[pl]} with {tl} BHP {u:.0f} against "
            f"{e:.0f} µs, {u / e:.1f}×).")
