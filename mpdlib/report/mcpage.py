"""Figures and tables of the ``monte-carlo`` chapter, from :mod:`mpdlib.analysis.mcchapter`'s data.

Every function takes dicts keyed ``(case, tuning)`` (the batches, their
consistency, their Cramér–Rao bounds) or the chapter's end-of-run summary;
pressures are drawn and tabulated in bar.
"""

import matplotlib.pyplot as plt

from mpdlib import units
from mpdlib.analysis.consistency import friction_rmse
from mpdlib.report.tables import markdown_table
from mpdlib.report.plotting import styled


def _cases(res):
    return list(dict.fromkeys(c for c, _ in res))


def _tunings(res):
    return list(dict.fromkeys(tn for _, tn in res))


@styled
def nees_figure(res, cons):
    """Average NEES and average NIS per measurement of every case and tuning, with the NEES's 95 % band."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    for j, c in enumerate(_cases(res)):
        for tn, ls in zip(_tunings(res), ("-", "--")):
            cs, r = cons[c, tn], res[c, tn]
            axes[0, j].semilogy(r.t_s, cs["anees"], ls=ls, lw=1, label=tn)
            dims = cs["nis_dims"]
            have = dims > 0
            axes[1, j].semilogy(r.t_s[have], (cs["anis"][have] * r.n_runs / dims[have]), ls=ls, lw=0.8, label=tn)
        lo, hi = cons[c, _tunings(res)[0]]["nees_band"]
        axes[0, j].axhspan(lo, hi, color="tab:green", alpha=0.2, label="95 % band")
        axes[0, j].set_title(c, fontsize=9)
        axes[0, j].set_ylabel("average NEES")
        axes[1, j].axhline(1.0, color="tab:green")
        axes[1, j].set_ylabel("average NIS per measurement")
        axes[1, j].set_xlabel("time [s]")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.tight_layout()
    return fig


@styled
def rmse_crlb_figure(res, bnds, tuning="default"):
    """The friction's RMSE over the runs against the filter's σ and both Cramér–Rao bounds, per case, one tuning."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, c in zip(axes, _cases(res)):
        r = res[c, tuning]
        e, s = friction_rmse(r)
        b, bp = bnds[c, tuning]
        ax.semilogy(r.t_s, units.pa_to_bar(e), "k", lw=1.2, label=f"RMSE over {r.n_runs} runs")
        ax.semilogy(r.t_s, units.pa_to_bar(s), "tab:red", ls="--", lw=1, label="filter's σ")
        ax.semilogy(b.t, units.pa_to_bar(b.friction_std()), "tab:blue", lw=1, label="CRLB, filter's random walks")
        ax.semilogy(bp.t, units.pa_to_bar(bp.friction_std()), "tab:green", lw=1, label="CRLB, true plant")
        ax.set_title(c, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("friction at 1000 l/min [bar]")
    axes[0].legend()
    fig.tight_layout()
    return fig


def consistency_table(cons):
    """Markdown: per case and tuning, the mean NEES after the warm-up against its band, time inside, NIS."""
    rows = [[c, tn, cs["n_states"], cs["nees_mean_after_300s"],
             f"{cs['nees_band'][0]:.2f}–{cs['nees_band'][1]:.2f}", 100 * cs["nees_inside_frac"],
             cs["nis_mean_per_dim"], 100 * cs["nis_inside_frac"]] for (c, tn), cs in cons.items()]
    return markdown_table(["case", "tuning", "states", "mean NEES (after 300 s)", "95 % band", "time inside [%]",
                           "NIS per measurement (ideal 1)", "NIS time inside [%]"], rows)


def end_table(summary):
    """Markdown: the end-of-run friction RMSE, σ and bounds, and the BHP spread, per ``"<case> / <tuning>"``."""
    rows = []
    for key, s in summary.items():
        c, tn = key.split(" / ")
        e = s["friction_rmse_final_bar"]
        rows.append([c, tn, e, s["friction_sigma_final_bar"], s["crlb_ekf_final_bar"], s["crlb_plant_final_bar"],
                     e / s["crlb_plant_final_bar"], *s["bhp_rmse_p5_p50_p95_bar"]])
    return markdown_table(["case", "tuning", "friction RMSE [bar]", "filter's σ [bar]", "CRLB (filter's walks) [bar]",
                           "CRLB (true plant) [bar]", "RMSE / CRLB (plant)", "BHP RMSE p5 [bar]", "p50", "p95"], rows)


def sweep_table(df):
    """Markdown: the sweep summary's means per grid point (:func:`mpdlib.studies.sweep.summarize`)."""
    cols = [c for c in df.columns if c.endswith("mean")]
    rows = [[*((k,) if not isinstance(k, tuple) else k), *(df.loc[k, c] for c in cols)] for k in df.index]
    return markdown_table(list(df.index.names) + [c.replace(".mean", "").replace("_mean", "") for c in cols], rows)


EFFICIENT_RATIO = 1.2
"""An estimator whose RMSE over the runs is within this factor of the Cramér–Rao bound of the true plant is called
close to efficient (a 20 % margin: with 200 runs the RMS itself is known to about ±5 %, 1/√(2N))."""

CONVERGED_REL = 0.05
"""A run's friction has converged when its final friction at 1000 l/min is within this fraction of the truth (the
estimation pages' rule)."""


def efficiency_word(ratio):
    """How close an RMSE ``ratio`` times the Cramér–Rao bound is to efficient, by :data:`EFFICIENT_RATIO`."""
    if ratio <= EFFICIENT_RATIO:
        return "close to efficient"
    if ratio <= 2.0:
        return "not efficient, though within a factor 2 of the bound"
    return "far from efficient"


def converged_runs(r, rel=CONVERGED_REL):
    """How many runs of a batch end with the friction (the third state) within ``rel`` of its truth."""
    import numpy as np
    f, f_true = r.x[:, -1, 2], r.x_true[:, -1, 2]
    return int(np.sum(np.abs(f - f_true) <= rel * np.abs(f_true)))


def efficiency_text(summary, res, case="nominal (continuous BHP)", tuning="default", matched="matched to the plant",
                    delayed="delayed (BHP every 30 s, 30 s late)"):
    """The end-of-run paragraph: the friction's RMSE against the true plant's Cramér–Rao bound, worded by
    :data:`EFFICIENT_RATIO` (the rule is stated), the runs that converge, and the spread of the BHP error.

    ``summary``: :func:`mpdlib.analysis.mcchapter.end_summary`; ``res``: the batches, keyed ``(case, tuning)``.
    """
    s = summary[f"{case} / {tuning}"]
    ratio = s["friction_rmse_final_bar"] / s["crlb_plant_final_bar"]
    r = res[case, tuning]
    n_conv, n = converged_runs(r), r.n_runs
    text = (f"The friction's RMSE over the runs ends at {s['friction_rmse_final_bar']:.4f} bar against a Cramér–Rao "
            f"bound of {s['crlb_plant_final_bar']:.4f} bar for the true plant ({ratio:.2f}×); we call an RMSE within "
            f"{EFFICIENT_RATIO:g}× the bound close to efficient, so with the {tuning} tuning the filter is "
            f"**{efficiency_word(ratio)}**")
    if ratio > EFFICIENT_RATIO:
        text += (f": its random walk on the friction forgets information the constant friction of the plant keeps "
                 f"(the bound with the filter's own random walks is {s['crlb_ekf_final_bar']:.4f} bar)")
    m = summary.get(f"{case} / {matched}")
    if m is not None:
        rm = m["friction_rmse_final_bar"] / m["crlb_plant_final_bar"]
        text += f". Tuned to the plant it ends at {rm:.2f}× the bound: {efficiency_word(rm)}"
    text += (f". The friction converges (final error within {100 * CONVERGED_REL:g} % of the truth) in {n_conv} of "
             f"the {n} runs, at the thesis's normal flows.")
    d = summary.get(f"{delayed} / {tuning}")
    sp = s["bhp_rmse_p5_p50_p95_bar"]
    text += (f" The run-to-run spread of the BHP error (per-run RMSE after 300 s, 5th to 95th percentile) is "
             f"{sp[0]:.3f}–{sp[2]:.3f} bar with continuous BHP")
    if d is not None:
        spd = d["bhp_rmse_p5_p50_p95_bar"]
        text += f" and {spd[0]:.3f}–{spd[2]:.3f} bar with mud-pulse telemetry"
    return text + ": a single realisation, as in the thesis, is representative."
