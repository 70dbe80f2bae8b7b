"""The ``other-wells`` chapter's table and figure, from :func:`mpdlib.analysis.otherwells.run_chapter`'s rows."""

import numpy as np

from mpdlib.analysis.otherwells import CASES, CONVERGED_REL
from mpdlib.report.plotting import styled


def table_rows(rows):
    """Rows of the page's table, by friction share: well, share, friction, static BHP, BHP RMSE per case, friction errors."""
    out = []
    for r in sorted(rows, key=lambda r: r["share"]["share"]):
        w = r["wellsim"]
        out.append([f"{r['well']} ({r['system'].upper()})", f"{100 * r['share']['share']:.2f}",
                    f"{r['share']['friction_bar']:.1f}", f"{r['share']['bhp_static_bar']:.0f}"]
                   + [f"{w[c]['bhp_rmse_after_300s_bar']:.2f}" for c in CASES]
                   + [f"{100 * w['delayed']['fqref_err_final_rel']:+.0f}",
                      f"{100 * r['design']['delayed']['fqref_err_final_rel']:+.2f}",
                      f"{100 * r['crlb_rel']['delayed']:.2f}"])
    return out


def answer_text(A, rows):
    """The page's first paragraph: the answer to the thesis's question, worded to the signs of the numbers."""
    d = {f"{r['well']} ({r['system'].upper()})": r for r in rows}
    lo, hi = A["by_share"][0], A["by_share"][-1]
    trend = lambda rho, up, down: up if rho > 0.3 else down if rho < -0.3 else "shows no clear trend"  # noqa: E731
    errs = [abs(r["wellsim"]["delayed"]["fqref_err_final_rel"]) for r in rows]
    conv_w = ", ".join(A["converged_wellsim"]) or "none"
    closer, further = "comes closer to the well's own", "moves further from the well's own"
    return (
        f"**Answer.** Across {len(rows)} wells and systems, with friction from {A['share_pct'][lo]:.2f} % ({lo}) to "
        f"{A['share_pct'][hi]:.2f} % ({hi}) of the hydrostatic BHP: where friction is a larger share of BHP, the "
        f"friction factor's Cramér–Rao bound "
        f"{trend(-A['spearman_share_vs_crlb'], 'falls (it is easier to identify)', 'rises')} (rank correlation "
        f"{A['spearman_share_vs_crlb']:+.1f}); the linear model's friction at 1000 l/min "
        f"{trend(-A['spearman_share_vs_friction_err'], closer, further)}"
        f" (rank correlation {A['spearman_share_vs_friction_err']:+.1f}); and the BHP error in bar "
        f"{trend(A['spearman_share_vs_bhp_rmse'], 'grows', 'shrinks')} (rank correlation "
        f"{A['spearman_share_vs_bhp_rmse']:+.1f}): its RMSE after the first 300 s, with BHP every 30 s and 30 s "
        f"late, is {d[lo]['wellsim']['delayed']['bhp_rmse_after_300s_bar']:.2f} bar on {lo} (the smallest share) and "
        f"{d[hi]['wellsim']['delayed']['bhp_rmse_after_300s_bar']:.2f} bar on {hi} (the largest). "
        f"On the design model F_a converges at normal flow in {len(A['converged_design'])} of {len(rows)} "
        f"(within {100 * CONVERGED_REL:g} %); against the high-fidelity wells the filter settles on a linear factor "
        f"that misses the well's friction at 1000 l/min by {100 * min(errs):.0f}–{100 * max(errs):.0f} % "
        f"(converged there: {conv_w}). So the model does not give better BHP in wells whose BHP changes more with "
        f"flow: a line through zero carries the same relative bias of a Herschel–Bulkley curve, and more friction "
        f"makes that bias more bar. These verdicts rest on our own wells (the thesis's well and two shipped variants) "
        f"against our high-fidelity model, not WeMod."
        if A["spearman_share_vs_bhp_rmse"] > 0.3 else
        f"**Answer.** Across {len(rows)} wells and systems the BHP error does not grow with the friction share "
        f"(rank correlation {A['spearman_share_vs_bhp_rmse']:+.1f}); see the table.")


@styled
def figure(rows):
    """BHP error and friction identification against the friction share of BHP, one marker per well and system."""
    import matplotlib.pyplot as plt
    share = np.array([100 * r["share"]["share"] for r in rows])
    order = np.argsort(share)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for case, mk in zip(CASES, ("o", "s", "^")):
        axes[0].plot(share[order], [rows[i]["wellsim"][case]["bhp_rmse_after_300s_bar"] for i in order], marker=mk,
                     label=f"{case} BHP")
    axes[0].set_ylabel("BHP RMSE after 300 s [bar]")
    axes[0].set_title("high-fidelity well", fontsize=9)
    ferr = [100 * abs(rows[i]["wellsim"]["delayed"]["fqref_err_final_rel"]) for i in order]
    derr = [100 * max(abs(rows[i]["design"]["delayed"]["fqref_err_final_rel"]), 1e-4) for i in order]
    crlb = [100 * rows[i]["crlb_rel"]["delayed"] for i in order]
    axes[1].semilogy(share[order], ferr, "o-", label="|error|, high-fidelity well")
    axes[1].semilogy(share[order], derr, "s-", label="|error|, design model")
    axes[1].semilogy(share[order], crlb, "k--", label="Cramér–Rao bound, design model")
    axes[1].axhline(100 * CONVERGED_REL, color="0.5", ls=":", lw=1, label=f"{100 * CONVERGED_REL:g} %")
    axes[1].set_ylabel("friction at 1000 l/min, end of run [%]")
    axes[1].set_title("friction factor, BHP every 30 s, 30 s late", fontsize=9)
    for ax in axes:
        for i in order:
            ax.annotate(f"{rows[i]['well']} {rows[i]['system'].upper()}", (share[i], ax.get_lines()[0].get_ydata()[
                list(order).index(i)]), fontsize=8, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("friction at 1000 l/min / hydrostatic BHP [%]")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.tight_layout()
    return fig
