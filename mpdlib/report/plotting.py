"""Figures of the thesis's kinds, drawn from a results table (edge units).

One style for the whole book: pressures in bar, flows in l/min, time in s;
legends say *truth*, *estimate* and *measurement*.
"""

import matplotlib.pyplot as plt
import numpy as np

STYLE = {"truth": dict(color="k", lw=1.4), "estimate": dict(color="tab:red", lw=1.2, ls="--"),
         "measurement": dict(color="tab:blue", ms=3.5, marker="o", ls="none")}


def _finish(fig, axes):
    for ax in np.ravel(axes):
        ax.grid(alpha=0.3)
    axes_flat = np.ravel(axes)
    axes_flat[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def flows(tab, ax=None):
    """Pump flows against time (thesis figures 6.1, 6.7)."""
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(8, 3))
    ax.plot(tab["t_s"], tab["q_in_lpm"], label=r"$q_{in}$ (main pump)")
    ax.plot(tab["t_s"], tab["q_out_lpm"], label=r"$q_{out}$ (extraction pump)", ls="--")
    if np.any(tab["q_fill_lpm"] != 0):
        ax.plot(tab["t_s"], tab["q_fill_lpm"], label=r"$q_f$ (fill pump)", ls=":")
    ax.set_ylabel("flow [l/min]")
    ax.legend(loc="best", fontsize=8)
    return _finish(fig, [ax])


def pressures(tab, show_measurements=True):
    """True, estimated and measured p_out and BHP (thesis figures 6.2a, 6.10a)."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    t = tab["t_s"]
    for ax, key, label in ((axes[0], "pout", r"$p_{out}$"), (axes[1], "bhp", "BHP")):
        ax.plot(t, tab[f"{key}_true_bar"], label="truth", **STYLE["truth"])
        ax.plot(t, tab[f"{key}_est_bar"], label="estimate", **STYLE["estimate"])
        if show_measurements and key == "bhp":
            m = np.isfinite(tab["bhp_meas_bar"])
            if m.sum() < 400:  # telemetry: show each sample at its stamp and its arrival
                ax.plot(tab["bhp_meas_stamp_s"][m], tab["bhp_meas_bar"][m], label="measurement (at its time stamp)",
                        **STYLE["measurement"])
                ax.plot(t[m], tab["bhp_meas_bar"][m], label="measurement (on arrival)", marker="x", ms=4,
                        ls="none", color="tab:green")
        ax.set_ylabel(f"{label} [bar]")
        ax.legend(loc="best", fontsize=8)
    return _finish(fig, axes)


def pressure_errors(tab, pout_outages=(), bhp_outages=()):
    """Estimated minus true p_out and BHP, with the filter's own 2-sigma band for BHP (6.2b).

    ``pout_outages`` / ``bhp_outages``: windows ``[(t0, t1), ...]`` shaded blue / orange.
    """
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    t = tab["t_s"]
    axes[0].plot(t, tab["pout_est_bar"] - tab["pout_true_bar"], color="tab:red", lw=1)
    axes[0].set_ylabel(r"$\hat p_{out} - p_{out}$ [bar]")
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    axes[1].plot(t, e, color="tab:red", lw=1, label="estimate − truth")
    axes[1].fill_between(t, -2 * tab["bhp_std_bar"], 2 * tab["bhp_std_bar"], color="tab:red", alpha=0.15,
                         label=r"filter's $\pm 2\sigma$")
    axes[1].set_ylabel(r"$\widehat{BHP} - BHP$ [bar]")
    axes[1].legend(loc="best", fontsize=8)
    for ax in axes:
        for windows, colour in ((pout_outages, "tab:blue"), (bhp_outages, "tab:orange")):
            for a, b in windows:
                ax.axvspan(a, b, color=colour, alpha=0.12)
    return _finish(fig, axes)


def states(tab, friction_label=r"friction at 1000 l/min [bar]"):
    """True and estimated h, rho_a and friction, with the filter's 2-sigma band (6.3a)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    t = tab["t_s"]
    for ax, key, ylab in ((axes[0], "h", "h [m]"), (axes[1], "rho", r"$\rho_a$ [kg/m³]"),
                          (axes[2], "fqref", friction_label)):
        unit = {"h": "m", "rho": "kgm3", "fqref": "bar"}[key]
        est, sd = tab[f"{key}_est_{unit}"], tab[f"{key}_std_{unit}"]
        ax.plot(t, tab[f"{key}_true_{unit}"], label="truth", **STYLE["truth"])
        ax.plot(t, est, label="estimate", **STYLE["estimate"])
        ax.fill_between(t, est - 2 * sd, est + 2 * sd, color="tab:red", alpha=0.15, label=r"estimate $\pm 2\sigma$")
        ax.set_ylabel(ylab)
    axes[0].legend(loc="best", fontsize=8)
    return _finish(fig, axes)


def state_errors(tab):
    """Estimated minus true h, rho_a and friction at 1000 l/min (6.3b)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    t = tab["t_s"]
    axes[0].plot(t, tab["h_est_m"] - tab["h_true_m"], color="tab:red", lw=1)
    axes[0].set_ylabel(r"$\hat h - h$ [m]")
    axes[1].plot(t, tab["rho_est_kgm3"] - tab["rho_true_kgm3"], color="tab:red", lw=1)
    axes[1].set_ylabel(r"$\hat\rho_a - \rho_a$ [kg/m³]")
    axes[2].plot(t, tab["fqref_est_bar"] - tab["fqref_true_bar"], color="tab:red", lw=1)
    axes[2].set_ylabel("friction error\nat 1000 l/min [bar]")
    return _finish(fig, axes)


def error_vs_flow(tab, after_s=300.0, marks_lpm=(80, 400)):
    """BHP error against the main-pump flow after the first ``after_s`` seconds, coloured by time."""
    after = tab["t_s"] >= min(after_s, tab["t_s"][-1])
    fig, ax = plt.subplots(figsize=(8, 3.4))
    sc = ax.scatter(tab["q_in_lpm"][after], (tab["bhp_est_bar"] - tab["bhp_true_bar"])[after], c=tab["t_s"][after],
                    s=4, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="time [s]")
    for q in marks_lpm:
        ax.axvline(q, color="0.5", ls=":", lw=1)
    ax.set_xlabel("q_in [l/min]")
    ax.set_ylabel("BHP estimate − truth [bar]")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def bhp_zoom_low_flow(tab, half_width_s=350.0):
    """:func:`bhp_zoom` around the first time the main-pump flow is at its lowest."""
    i_low = int(np.argmin(tab["q_in_lpm"] + 1e-6 * tab["t_s"]))
    tz = tab["t_s"][i_low]
    return bhp_zoom(tab, max(0.0, tz - half_width_s), min(tab["t_s"][-1], tz + half_width_s))


def bhp_zoom(tab, t0, t1):
    """BHP truth, estimate and telemetry in a time window (thesis figure 6.10b)."""
    m = (tab["t_s"] >= t0) & (tab["t_s"] <= t1)
    sub = {k: v[m] for k, v in tab.items()}
    fig = pressures(sub)
    fig.axes[0].remove()
    fig.axes[0].set_position([0.1, 0.12, 0.85, 0.8])
    return fig


def friction_convergence(runs):
    """Friction-at-1000-l/min estimate against time for several runs (label -> table)."""
    fig, ax = plt.subplots(figsize=(8, 3.6))
    first = next(iter(runs.values()))
    ax.plot(first["t_s"], first["fqref_true_bar"], label="truth", **STYLE["truth"])
    for label, tab in runs.items():
        ax.plot(tab["t_s"], tab["fqref_est_bar"], lw=1.2, label=label)
    ax.set_ylabel("friction at 1000 l/min [bar]")
    ax.legend(loc="best", fontsize=7)
    return _finish(fig, [ax])
