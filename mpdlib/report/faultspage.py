"""Text, tables and figures of the sensor-faults chapter (``notebooks/sensor-faults.md``)."""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib.report.plotting import COLOURS, STYLE, styled
from mpdlib.report.summary import item
from mpdlib.report.tables import markdown_table
from mpdlib.studies.sensorfaults import FAULTS, OUTSIDE_AFTER_FLAG_S, TARGETS, targets_met

LABELS = {"nan": "NaN in p_out", "inf": "+inf in BHP", "spike": "one 50-bar p_out spike", "stuck": "p_out stuck",
          "negative_flow": "q_in sign-flipped", "bad_stamp": "mis-stamped BHP packets"}


def _v(x, nd=2):
    return "—" if x is None else f"{x:.{nd}f}"


def fault_table(metrics, system):
    """One row per fault: window, BHP error with and without the guard, flag, delay, time outside ±2σ, target."""
    rows = []
    for name in FAULTS:
        g = metrics[system][name]
        u = metrics.get("unguarded", {}).get(system, {}).get(name)
        unguarded = ("run lost" if u is not None and not u["run_completed"] else _v(u["max_bhp_err_bar"])
                     if u is not None else "—")
        rows.append([LABELS[name], f"{g['window_s'][0]:g}–{g['window_s'][1]:g}" if g["run_completed"] else "—",
                     _v(g["max_bhp_err_bar"]) if g["run_completed"] else "run lost",
                     _v(g.get("added_bhp_err_bar")), unguarded,
                     "yes" if g["flagged"] else "no", _v(g["flag_delay_s"], 0),
                     _v(g.get("outside_2sigma_after_flag_s"), 0), "yes" if targets_met(g, name) else "**no**"])
    return markdown_table(["fault", "window [s]", "max BHP error, guarded [bar]", "of it added by the fault [bar]",
                           "max BHP error, unguarded [bar]", "flagged",
                           "flag delay [s]", "longest outside ±2σ after the flag [s]", "target met"], rows)


def summary_items(metrics, systems):
    """The chapter's summary box: how many of the faults meet the issue's targets, and the unguarded baseline."""
    met = [(s, n) for s in systems for n in FAULTS if targets_met(metrics[s][n], n)]
    total = len(systems) * len(FAULTS)
    worst = max(((metrics[s][n]["max_bhp_err_bar"] or 0.0, s, n) for s in systems for n in FAULTS))
    ung = metrics.get("unguarded", {})
    lost = sum(not ung[s][n]["run_completed"] for s in ung for n in FAULTS)
    worst_u = max(((ung[s][n]["max_bhp_err_bar"] or 0.0, s, n) for s in ung for n in FAULTS), default=None)
    base = (f"; without the guard {lost} of {sum(len(v) for v in ung.values())} runs are lost and the worst error is "
            f"{worst_u[0]:.1f} bar ({LABELS[worst_u[2]]}, {worst_u[1].upper()})") if worst_u else ""
    return [item("Bad data in, a sensible estimate out: NaN, inf, a 50-bar spike, a stuck p_out, a sign-flipped "
                 "flow and mis-stamped packets, each survived and flagged (BHP every 30 s, 30 s late)",
                 f"{len(met)} of {total} fault runs meet their target; the worst BHP error with the guard is "
                 f"{worst[0]:.2f} bar ({LABELS[worst[2]]}, {worst[1].upper()}){base}",
                 "every target met" if len(met) == total else f"{total - len(met)} target(s) missed",
                 "our high-fidelity well",
                 "Targets: the run completes; NaN, inf and the spike leave the error under "
                 f"{TARGETS['spike']:g} bar; a stuck p_out is flagged within 60 s; a sign-flipped flow is flagged at "
                 f"once and the error stays under {TARGETS['negative_flow']:g} bar; mis-stamped packets are dropped "
                 f"and flagged; after a flag the true BHP leaves ±2σ for at most {OUTSIDE_AFTER_FLAG_S:g} s.")]


@styled
def error_figure(runs, system, after_s=900.0):
    """The BHP error through each fault, with and without the guard, and the guarded filter's ±2σ."""
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.6), sharex=False, layout="constrained")
    for ax, name in zip(axes.flat, FAULTS):
        t0, t1 = FAULTS[name][1], FAULTS[name][2]
        lim, peak = 2.0, {}
        for guard, style in (("unguarded", dict(color="0.55", lw=1.0, label="without the guard")),
                             ("guarded", dict(color=COLOURS["estimate"], lw=1.3, label="with the guard"))):
            res, err = runs.get((system, name, guard), (None, None))
            if res is None:
                if err:
                    ax.text(0.02, 0.04, f"{guard}: run lost", transform=ax.transAxes, fontsize=8).set_in_layout(False)
                continue
            tab = res.table
            w = (tab["t_s"] >= t0 - 200) & (tab["t_s"] <= t1 + after_s)
            e = tab["bhp_est_bar"][w] - tab["bhp_true_bar"][w]
            since = tab["t_s"][w] >= t0                  # the range follows the error from the fault's start on
            ok = since & np.isfinite(e)
            peak[guard] = float(np.max(np.abs(e[ok]))) if ok.any() else float("nan")
            pre = ~since & np.isfinite(e)
            if guard == "guarded" and pre.any():
                peak["before"] = float(np.max(np.abs(e[pre])))
            ax.plot(tab["t_s"][w], e, **style)
            if guard == "guarded":
                sd = 2 * tab["bhp_std_bar"][w]
                ax.fill_between(tab["t_s"][w], -sd, sd, color=STYLE["band"]["color"], alpha=0.2, lw=0,
                                label="±2σ (with the guard)")
                if np.isfinite(peak[guard]):
                    lim = max(lim, 1.3 * peak[guard])
        ax.set_ylim(-lim, lim)                     # zoomed to the guarded error; what it clips is stated
        u = peak.get("unguarded")
        notes = []
        if u is not None and np.isfinite(u) and u > lim:
            notes.append(f"without the guard: up to {u:.1f} bar")
        if peak.get("before", 0.0) > lim:
            notes.append(f"before the fault: up to {peak['before']:.1f} bar")
        if notes:                                 # inside the panel, outside the layout (it must not shrink the axes)
            ax.text(0.98, 0.96, "clipped, " + "\nclipped, ".join(notes), transform=ax.transAxes, fontsize=8,
                    va="top", ha="right", bbox=dict(boxstyle="round", fc="white", ec="0.6", alpha=0.9)
                    ).set_in_layout(False)
        ax.axvspan(t0, t1, color="0.85", alpha=0.6, lw=0, label="fault")
        ax.set_title(LABELS[name])
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("BHP error [bar]")
    axes[1, 0].set_ylabel("BHP error [bar]")
    seen = {}
    for ax in axes.flat:                         # every entry any panel draws (a lost run draws no line)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    fig.legend(list(seen.values()), list(seen), loc="outside upper center", ncol=4)
    return fig
