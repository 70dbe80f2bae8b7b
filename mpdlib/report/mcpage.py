"""Figures and tables of the ``monte-carlo`` chapter, from :mod:`mpdlib.analysis.mcchapter`'s data.

Every function takes dicts keyed ``(case, tuning)`` (the batches, their
consistency, their Cramér–Rao bounds) or the chapter's end-of-run summary;
pressures are drawn and tabulated in bar.
"""

import matplotlib.pyplot as plt

from mpdlib import units
from mpdlib.analysis.consistency import friction_rmse
from mpdlib.report.tables import markdown_table


def _cases(res):
    return list(dict.fromkeys(c for c, _ in res))


def _tunings(res):
    return list(dict.fromkeys(tn for _, tn in res))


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
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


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
    axes[0].legend(fontsize=7)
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
