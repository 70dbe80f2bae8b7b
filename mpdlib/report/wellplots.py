"""Figures of the high-fidelity well chapters: ``well-model``, ``friction`` and ``pressure-drop``.

Each function draws one figure of a chapter from the plain data of
:mod:`mpdlib.analysis.wellsummary`, :mod:`mpdlib.analysis.verification`,
:mod:`mpdlib.analysis.pressuredrop` or :mod:`mpdlib.analysis.frictionfit` and returns
the :class:`~matplotlib.figure.Figure`; the dicts are keyed by system (``"agr"``,
``"ors"``) and drawn in their order. Pressures are shown in bar, flows in l/min.
"""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib.plant.wellsim import rheology as rh
from mpdlib.report.plotting import COLOURS, STYLE, styled
from mpdlib.units import m3s_to_lpm, pa_to_bar as bar

COL = {"agr": COLOURS["agr"], "ors": COLOURS["ors"]}
"""Colour of each system (:data:`mpdlib.report.plotting.COLOURS`)."""

INSET_PT = 8
"""Tick and title size of the insets (the book's smallest text)."""

RISER_FLUID = {"agr": "seawater", "ors": "air"}
"""What is above the mud in the riser."""


@styled
def density_split(profiles, temperature, geometry):
    """Static temperature, and the in-situ density split into compression and thermal expansion.

    ``profiles``: ``{system: steady_profiles(...)}`` of :mod:`mpdlib.analysis.wellsummary`.
    """
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True, layout="constrained")
    zz = np.linspace(0.0, geometry.total_depth, 400)
    axes[0].plot(temperature(zz), zz, "k")
    axes[0].set_xlabel("T [°C]")
    axes[0].set_ylabel("depth [m]")
    for s, st in profiles.items():
        comp, therm = st["compression_pct"], st["thermal_pct"]
        axes[1].plot(comp, st["z"], "--", color=COL[s], label=f"{s.upper()} compression")
        axes[1].plot(therm, st["z"], ":", color=COL[s], label=f"{s.upper()} thermal expansion")
        axes[1].plot(comp + therm, st["z"], "-", color=COL[s], label=f"{s.upper()} net")
    axes[1].axvline(0, color="0.6", lw=0.8)
    axes[1].set_xlabel("ρ/ρ_ref − 1 [%]")
    axes[1].legend()
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.axhline(geometry.pump_depth, color="0.5", lw=0.8)
    axes[0].invert_yaxis()
    return fig


@styled
def pressure_profiles(profiles, geometry):
    """Pressure along depth at the flow of ``profiles``, and what the circulation adds to it."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), sharey=True, layout="constrained")
    for s, st in profiles.items():
        p1, p0_ = st["profile"], st["profile_rest"]
        axes[0].plot(bar(p1["p_annulus"]), p1["z_annulus"], "-", color=COL[s], label=f"{s.upper()} annulus + riser")
        axes[0].plot(bar(p1["p_string"]), p1["z_string"], "--", color=COL[s], label=f"{s.upper()} string")
        axes[1].plot(bar(p1["p_annulus"] - p0_["p_annulus"]), p1["z_annulus"], "-", color=COL[s],
                     label=f"{s.upper()} annulus")
        axes[1].plot(bar(p1["p_string"] - p0_["p_string"]), p1["z_string"], "--", color=COL[s],
                     label=f"{s.upper()} string")
        axes[1].plot([bar(p1["p_string"][-1] - p0_["p_string"][-1]), bar(p1["p_annulus"][0] - p0_["p_annulus"][0])],
                     [geometry.total_depth] * 2, "o", color=COL[s], ms=4)
    ins = axes[0].inset_axes([0.52, 0.6, 0.44, 0.3])
    for s, st in profiles.items():
        p1 = st["profile"]
        top = p1["z_annulus"] <= 400
        ins.plot(bar(p1["p_annulus"][top]), p1["z_annulus"][top], "-", color=COL[s])
        ins.axhline(geometry.pump_depth - st["h"], color=COL[s], lw=0.6, ls=":")
    ins.set_ylim(400, 0)
    ins.set_title("riser top: seawater or air above the mud", fontsize=INSET_PT)
    ins.tick_params(labelsize=INSET_PT)
    ins.grid(alpha=0.3)
    axes[0].set_xlabel("p [bar]")
    axes[1].set_xlabel("p(q) − p(0) [bar]")
    axes[0].set_ylabel("depth [m]")
    for ax in axes:
        ax.axhline(geometry.pump_depth, color="0.5", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left" if ax is axes[0] else "lower right")
    axes[0].invert_yaxis()
    return fig


@styled
def friction_factor(turbulent, muds):
    """The API friction factor for n = 1 and for each mud's n, and its deviation from Blasius and Colebrook.

    ``turbulent``: :func:`~mpdlib.analysis.verification.rheology.turbulent_checks`; ``muds``: ``{system: Mud}``.
    """
    Re_t, f_api = turbulent["Re"], turbulent["f_api"]
    f_blasius, f_cole = turbulent["f_blasius"], turbulent["f_colebrook"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    Re_all = np.geomspace(100, 1e5, 400)
    axes[0].loglog(Re_all, rh.friction_factor(Re_all, 1.0), "k", label="API, n = 1")
    for s, m in muds.items():
        axes[0].loglog(Re_all, rh.friction_factor(Re_all, m.n), color=COL[s], label=f"API, n = {m.n:g} ({s.upper()})")
    axes[0].loglog(Re_all[Re_all < 3000], 16 / Re_all[Re_all < 3000], ":", color="0.4", label="16/Re")
    axes[0].loglog(Re_t, f_blasius, "--", color="tab:green", label="Blasius")
    axes[0].set_xlabel("Re_G")
    axes[0].set_ylabel("Fanning f")
    axes[0].legend()
    axes[1].semilogx(Re_t, 100 * (f_api / f_blasius - 1), "tab:green", label="API / Blasius − 1")
    axes[1].semilogx(Re_t, 100 * (f_api / f_cole - 1), "tab:purple", label="API / Colebrook − 1")
    axes[1].set_xlabel("Re")
    axes[1].set_ylabel("deviation [%]")
    axes[1].legend()
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    return fig


@styled
def grid_runs(runs):
    """BHP of the flow-program run, and its difference to the run on the finer grid.

    ``runs``: ``{system: (run, run_fine)}`` of :func:`~mpdlib.analysis.verification.transient.run_flow_program`.
    """
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, layout="constrained")
    for s, (ra, rb) in runs.items():
        a, b = ra["series"], rb["series"]
        axes[0].plot(a[:, 0], bar(a[:, 1]), color=COL[s], label=f"{s.upper()}, {ra['n_cells']} volumes")
        axes[1].plot(a[:, 0], bar(a[:, 1] - b[:, 1]), color=COL[s], label=f"{s.upper()}")
    n, n_fine = ra["n_cells"], rb["n_cells"]
    axes[0].set_ylabel("BHP [bar]")
    axes[1].set_ylabel(f"BHP({n}) − BHP({n_fine}) [bar]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    return fig


@styled
def pump_stop(runs, t_stop, t_restart):
    """BHP and static BHP, p_out, main-pump rate and bit flow through a pump stop.

    ``runs``: ``{system: pump_stop_run(...)}`` of :mod:`~mpdlib.analysis.verification.pumpstop`.
    A stop longer than 400 s gets an inset zoomed on the ramp down.
    """
    fig, axes = plt.subplots(3, 2, figsize=(10, 7.5), sharex=True, layout="constrained")
    for j, (s, r) in enumerate(runs.items()):
        t = r["t"]
        axes[0, j].plot(t, bar(r["bhp"]), color=COL[s], label="BHP")
        axes[0, j].plot(t, bar(r["bhp_static_i"]), "--", color="0.3", lw=1, label="static BHP at the same level")
        axes[1, j].plot(t, bar(r["p_out"]), color=COL[s])
        axes[2, j].plot(t, m3s_to_lpm(r["q_in"]), "k", lw=1, label="q_in (main pump)")
        axes[2, j].plot(t, m3s_to_lpm(r["q_bit"]), color=COL[s], lw=1.2, label="bit flow")
        axes[0, j].set_title(s.upper())
        axes[0, j].set_ylabel("BHP [bar]")
        axes[1, j].set_ylabel("p_out [bar]")
        axes[2, j].set_ylabel("flow [l/min]")
        axes[2, j].set_xlabel("t [s]")
        if t_restart - t_stop > 400:          # long stop: zoom on the ramp down, which is then narrow
            ins = axes[2, j].inset_axes([0.35, 0.3, 0.3, 0.55])
            zoom = (t > t_stop - 5) & (t < t_stop + 90)
            ins.plot(t[zoom], m3s_to_lpm(r["q_in"][zoom]), "k", lw=1)
            ins.plot(t[zoom], m3s_to_lpm(r["q_bit"][zoom]), color=COL[s], lw=1.2)
            ins.tick_params(labelsize=INSET_PT)
            ins.grid(alpha=0.3)
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend()
    axes[2, 0].legend(loc="lower right")
    return fig


@styled
def connection(cases, t_stop, t_restart):
    """Standpipe, drained string, BHP and p_out through a pump stop, with and without the drill-string valve.

    ``cases``: ``{system: connection_cases(...)}`` of :mod:`~mpdlib.analysis.verification.pumpstop`.
    """
    style = {"dsv": ("-", "DSV"), "none": ("--", "no valve"), "none_low": (":", "no valve, low level")}
    fig, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, layout="constrained")
    for j, (s, runs) in enumerate(cases.items()):
        for k, r in runs.items():
            ls, label = style[k]
            t = r["t"]
            axes[0, j].semilogy(t, bar(r["p_sp"]), ls, color=COL[s], label=label)
            axes[1, j].plot(t, r["drained"], ls, color=COL[s], label=label)
            axes[2, j].plot(t, bar(r["bhp"] - r["bhp"][0]), ls, color=COL[s], label=label)
            axes[3, j].plot(t, bar(r["p_out"] - r["p_out"][0]), ls, color=COL[s], label=label)
        axes[0, j].set_title(s.upper())
        for ax, lab in zip(axes[:, j], ("standpipe [bar abs]", "string above the mud [m]", "BHP − BHP(0) [bar]",
                                         "p_out − p_out(0) [bar]")):
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
            ax.axvspan(t_stop, t_restart, color="0.9", zorder=0)
        axes[3, j].set_xlabel("t [s]")
        axes[1, j].invert_yaxis()
    axes[0, 0].legend()
    return fig


@styled
def pressure_drop_profiles(comparisons, q_lpm):
    """High-fidelity and simplified pressure along depth, and their difference along the annulus.

    ``comparisons``: ``{system: profile_comparison(...)}`` of :mod:`mpdlib.analysis.pressuredrop`.
    """
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), layout="constrained")
    for j, (system, c) in enumerate(comparisons.items()):
        pr = c["profile"]
        ax = axes[0, j]
        ax.plot(bar(pr["p_annulus"]), pr["z_annulus"], label="high-fidelity: annulus + riser", **STYLE["truth"])
        ax.plot(bar(pr["p_string"]), pr["z_string"], "0.5", lw=1, label="high-fidelity: drill string")
        ax.plot(bar(c["p_simplified"]), c["z_simplified"], label="simplified, from the mud log", **STYLE["estimate"])
        ax.invert_yaxis()
        ax.set_xlabel("pressure [bar]")
        ax.set_ylabel("depth below the rig [m]")
        ax.set_title(f"{system.upper()} ({RISER_FLUID[system]} above the mud), {q_lpm:g} l/min")
        ax.legend()
        ax.grid(alpha=0.3)
        ax = axes[1, j]
        ax.plot(bar(c["difference"]), pr["z_annulus"], "tab:red", lw=1.2)
        ax.axhline(c["pump_depth"], color="0.6", lw=0.8, ls=":")
        ax.axhline(c["surface_depth"], color="tab:blue", lw=0.8, ls=":")
        ax.invert_yaxis()
        ax.set_xlabel("simplified − high-fidelity [bar]")
        ax.set_ylabel("depth below the rig [m]")
        ax.grid(alpha=0.3)
    return fig


@styled
def pressure_drop_vs_flow(curves):
    """BHP and p_out of the two simplified set-ups minus the high-fidelity well's, against flow.

    ``curves``: ``{system: pressure_drop_curves(...)}`` of :mod:`mpdlib.analysis.pressuredrop`.
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=False, layout="constrained")
    for ax, (system, cv) in zip(axes, curves.items()):
        ax.plot(cv["q"], cv["bhp_pit"] - cv["bhp_hifi"], "tab:red", marker="o", ms=3, label="BHP, from the mud log")
        ax.plot(cv["q"], cv["bhp_fit"] - cv["bhp_hifi"], "tab:red", ls="--", marker="s", ms=3, label="BHP, fitted ρ_a")
        ax.plot(cv["q"], cv["pout_pit"] - cv["pout_hifi"], "tab:blue", marker="o", ms=3,
                label="p_out, from the mud log")
        ax.plot(cv["q"], cv["pout_fit"] - cv["pout_hifi"], "tab:blue", ls="--", marker="s", ms=3,
                label="p_out, fitted ρ_a")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(f"{system.upper()} ({RISER_FLUID[system]} in the riser)")
        ax.set_xlabel("q_in [l/min]")
        ax.set_ylabel("simplified − high-fidelity [bar]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    return fig


@styled
def bhp_vs_flow(results):
    """Steady BHP against flow with an inset on the first 100 l/min (thesis figure 4.1).

    ``results``: ``{system: fit_family(...)}`` of :mod:`mpdlib.analysis.frictionfit`.
    """
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
    for ax, (s, res) in zip(axes, results.items()):
        smp = res["samples"]
        ax.plot(smp["q_lpm"], smp["bhp_bar"], "k", lw=1.4)
        ax.set_title(f"{s.upper()}")
        ax.set_xlabel("q_in [l/min]")
        ax.set_ylabel("BHP [bar]")
        ax.grid(alpha=0.3)
        ins = ax.inset_axes([0.5, 0.1, 0.45, 0.4])
        m = smp["q_lpm"] <= 100
        ins.plot(smp["q_lpm"][m], smp["bhp_bar"][m], "k", lw=1.2)
        ins.tick_params(labelsize=INSET_PT)
        ins.grid(alpha=0.3)
    return fig


@styled
def friction_fits(results, fit_min_lpm, labels):
    """The well's friction and the fitted models, and each fit's error (thesis figure 4.2).

    ``results``: ``{system: fit_family(...)}``; ``labels``: legend label of each model name.
    """
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, layout="constrained")
    for j, (s, res) in enumerate(results.items()):
        smp, fits = res["samples"], res["fits"]
        q = smp["q_lpm"]
        axes[0, j].plot(q, smp["friction_bar"], "k", lw=2, label="high-fidelity well")
        for name, f in fits.items():
            axes[0, j].plot(q, f["curve_bar"], lw=1, label=labels[name])
            axes[1, j].plot(q, f["curve_bar"] - smp["friction_bar"], lw=1, label=labels[name])
        for ax in axes[:, j]:
            ax.axvspan(0, fit_min_lpm, color="0.85", zorder=0)
            ax.grid(alpha=0.3)
        axes[0, j].set_title(s.upper())
        axes[0, j].set_ylabel("friction [bar]")
        axes[1, j].set_ylabel("fit − well [bar]")
        axes[1, j].set_xlabel("q_in [l/min]")
    axes[0, 0].legend()
    return fig
