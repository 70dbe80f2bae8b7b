"""Tables, text and figures of the ``consistency-wellsim`` chapter (:mod:`mpdlib.analysis.wellconsistency`).

Every number comes from the summaries of the runs; the functions only word and draw them.
"""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib.analysis.wellconsistency import TELEMETRY, TUNING_LABELS
from mpdlib.report.tables import fmt, markdown_table
from mpdlib.report.plotting import styled


def _f(v, d=2):
    return "—" if v is None or not np.isfinite(v) else f"{v:.{d}f}"


SHORT = {"thesis": "thesis's", "bias": "bias (matching)", "flow_bias": "flow_bias (ML)"}
"""Short names of the tunings for the tables' narrow column."""


def _case_table(summ, band, headers, cells):
    """A Markdown table with one row per case of ``summ`` that has ``band``: case, filter, then ``cells(b)``."""
    rows = [[f"{system.upper()}, {tel}", SHORT[tun], *cells(s[band])]
            for (system, tel, tun), s in summ.items() if band in s]
    return markdown_table(["case", "filter", *headers], rows)


def summary_table(summ, band="all"):
    """One row per case: BHP coverage, ANEES of BHP and of (h, ρ_a), ANIS (each with its steps inside the band)."""
    return _case_table(summ, band, ["BHP in ±2σ", "ANEES BHP", "ANEES (h, ρ_a)", "ANIS per measurement"], lambda b: [
        _f(b["bhp_coverage_2sigma"]), f"{fmt(b['anees_bhp_mean'])} ({100 * b['anees_bhp_inside_frac']:.0f} %)",
        fmt(b["anees_hr_mean"]), f"{_f(b['anis_per_dim_mean'])} ({100 * b['anis_inside_frac']:.0f} %)"])


def error_table(summ, band="all"):
    """One row per case: the BHP RMSE split into the mismatch (its mean over the seeds) and the noise, and σ."""
    return _case_table(summ, band, ["BHP RMSE [bar]", "mismatch RMS [bar]", "noise RMS [bar]", "mean filter σ [bar]"],
                       lambda b: [_f(b[k], 3) for k in ("bhp_rmse_bar", "bhp_mismatch_rms_bar", "bhp_noise_rms_bar",
                                                        "bhp_std_mean_bar")])


def verdict(summ, n_runs):
    """The page's lead: for each system and telemetry, does the default tuning's band hold, and the thesis's?"""
    lines = []
    for system in ("agr", "ors"):
        for tel in TELEMETRY:
            th, fb = summ.get((system, tel, "thesis")), summ.get((system, tel, "flow_bias"))
            if th is None or fb is None:
                continue
            a, b = th["all"], fb["all"]
            lines.append(f"- **{system.upper()}, {tel} BHP:** the thesis's filter holds the true BHP inside its ±2σ "
                         f"{100 * a['bhp_coverage_2sigma']:.0f} % of the time (ANEES of BHP {fmt(a['anees_bhp_mean'])}, "
                         f"consistent: 1); with the flow-dependent model-error state {100 * b['bhp_coverage_2sigma']:.0f} % (ANEES "
                         f"{fmt(b['anees_bhp_mean'])}), at a BHP RMSE of {b['bhp_rmse_bar']:.3f} bar against "
                         f"{a['bhp_rmse_bar']:.3f} bar.")
    return (f"Over {n_runs} seeds per case, each with its own sensor noise and flow disturbance, on the batched "
            f"filter's incompressible model (the chapters' default adds the compressible model to the same tuning, "
            f"see each chapter's tuning table):\n\n" + "\n".join(lines))


def why_not(summ):
    """Where the averages leave their bands, and why, in numbers."""
    fb = [(k, s["all"]) for k, s in summ.items() if k[2] == "flow_bias"]
    if not fb:
        return ""
    mis = max(b["bhp_mismatch_rms_bar"] / max(b["bhp_rmse_bar"], 1e-12) for _, b in fb)
    inside = max(b["anees_bhp_inside_frac"] for _, b in fb)
    hr = min(b["anees_hr_mean"] for _, b in fb)
    return (f"**Why the step-by-step averages sit outside their bands.** The χ² band of an average over the runs "
            f"assumes errors that are independent from run to run. Against the well they are not: the model's "
            f"mismatch is the same in every seed. With the flow-dependent model-error state the mismatch (the BHP error averaged over "
            f"the seeds) makes up to {100 * mis:.0f} % of the BHP RMSE, so the average of e²/σ² over 200 seeds follows "
            f"the mismatch's own time course instead of scattering inside the narrow band around 1: at most "
            f"{100 * inside:.0f} % of the steps fall inside it, even where its time average is close to 1. The NEES "
            f"of (h, ρ_a) is at least {fmt(hr)} (consistent: 2): h and ρ_a carry the model's mismatch as a bias of "
            f"many of their σ. The model-error state is in BHP only, so these two states stay over-confident: they "
            f"are model-compensating parameters, not measurements of the level and the density.")


@styled
def anees_figure(cases):
    """ANEES of BHP over time, one panel per (system, telemetry), one line per tuning, with the 95 % band."""
    from mpdlib.analysis.wellconsistency import over_time
    keys = sorted({(s, t) for s, t, _ in cases}, key=lambda k: (k[0], list(TELEMETRY).index(k[1])))
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 2.6 * len(keys)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (system, tel) in zip(axes, keys):
        for (s, t, tun), c in cases.items():
            if (s, t) != (system, tel):
                continue
            ot = over_time(c)
            ax.semilogy(c["t_s"], ot["anees_bhp"], lw=0.9, label=TUNING_LABELS[tun])
            lo, hi = ot["anees_bhp_band"]
        ax.axhspan(lo, hi, color="0.8", label="95 % band")
        ax.set_ylabel("ANEES of BHP")
        ax.set_title(f"{system.upper()}, {tel} BHP", fontsize=10)
        ax.set_ylim(1e-2, 1e4)
        ax.grid(True, which="major", alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig
