"""The identifiability chapter's presentation: its figures, glued numbers and metrics file.

The figures draw the plain data of :mod:`mpdlib.analysis.identsweeps` and
:mod:`mpdlib.analysis.identcases` (relative bounds are fractions of the true
friction at 1000 l/min; flows in l/min, pressures in bar, times in s). Each
returns its :class:`matplotlib.figure.Figure`.
"""


import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm

from mpdlib.analysis.identifiability import EXCITATIONS
from mpdlib.report.plotting import styled
from mpdlib.report.tables import fmt

TEL_LABEL = {"continuous": "BHP every second", "delayed": "BHP every 30 s, 30 s late"}
"""Labels of the telemetries of :data:`mpdlib.analysis.identifiability.TELEMETRY`."""

REL_LABEL = "σ / friction at 1000 l/min"


@styled
def bound_vs_ekf(mc, target_bar, target_rel, n_seeds):
    """The CRLBs, the EKF's std and its RMS error along the run (:func:`~mpdlib.analysis.identcases.monte_carlo`)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, (key, d) in zip(axes, mc["curves"].items()):
        ax.semilogy(d["t"], d["plant"], "k", lw=1.6, label="CRLB, true plant")
        ax.semilogy(d["t"], d["ekfq"], "C0--", lw=1.4, label="CRLB with the EKF's random walks")
        ax.semilogy(d["t"], d["ekf"], "C1:", lw=2.0, label="EKF covariance (seed 1)")
        ax.semilogy(d["t"], d["rms"], "C3", lw=1.0, alpha=0.8, label=f"EKF RMS error, {n_seeds} seeds")
        ax.axhline(target_bar, color="0.5", ls="-.", lw=1, label=f"{100.0 * target_rel:.0f} % of the friction")
        ax.set_title(TEL_LABEL[key])
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("σ of friction at 1000 l/min [bar]")
    axes[0].legend()
    fig.tight_layout()
    return fig


@styled
def excitation_map(emap, base_amp_lpm, base_period_s, target_rel):
    """The relative bound over amplitude x period (:func:`~mpdlib.analysis.identsweeps.excitation_map`)."""
    amps, periods, grid = emap["amplitudes_lpm"], emap["periods_s"], emap["rel"]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8), sharey=True)
    norm = LogNorm(vmin=max(1e-3, min(g[g > 0].min() for g in grid.values())), vmax=max(g.max() for g in grid.values()))
    for ax, (key, g) in zip(axes, grid.items()):
        pc = ax.pcolormesh(periods, amps, g, norm=norm, cmap="viridis", shading="nearest")
        if amps.size > 1 and periods.size > 1 and g.min() < target_rel < g.max():
            ax.contour(periods, amps, g, levels=[target_rel], colors="w", linewidths=1.5)
        ax.plot(base_period_s, base_amp_lpm, "r*", ms=10)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(TEL_LABEL[key])
        ax.set_xlabel("period [s]")
    axes[0].set_ylabel("amplitude of q_in [l/min]")
    fig.colorbar(pc, ax=axes, label=REL_LABEL)
    return fig


@styled
def amplitude_line(line, thesis_rel, target_rel):
    """The relative bound against the amplitude, sine and square (:func:`~mpdlib.analysis.identsweeps.amplitude_line`).

    ``thesis_rel[telemetry]`` is the bound on the nominal profile.
    """
    fine = line["amplitudes_lpm"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, key in zip(axes, TEL_LABEL):
        for kind, st in zip(EXCITATIONS, ("C0", "C2")):
            ax.loglog(fine[1:], line["rel"][key, kind][1:], st, lw=1.5, label=f"{kind}, period {line['period_s']:g} s")
        ax.loglog(fine[1:], line["line_fit"][key], "k:", lw=1, label="straight-line fit estimate (sine)")
        ax.axhline(thesis_rel[key], color="C3", lw=1.2, label="thesis's nominal profile")
        ax.axhline(line["no_excitation_rel"][key], color="C1", ls="--", lw=1, label="q_in constant (priors only)")
    return _pair(fig, axes, list(TEL_LABEL.values()), "amplitude of q_in [l/min]", target_rel, 9)


def _pair(fig, axes, titles, xlabel, target_rel, legend_size):
    """Two log-log panels of the relative bound: the target line, titles, labels, grid, the legend on the first."""
    for ax, title in zip(axes, titles):
        ax.axhline(target_rel, color="0.5", ls="-.", lw=1)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel(REL_LABEL)
    axes[0].legend(fontsize=legend_size)
    fig.tight_layout()
    return fig


@styled
def noise(sweep, sigma_bhp_bar, marks, target_rel):
    """The relative bound against the BHP noise (:func:`~mpdlib.analysis.identsweeps.noise_sweep`).

    ``marks[design][telemetry]``: the bound at the thesis's sensor noise ``sigma_bhp_bar``.
    """
    s_bhp = sweep["sigma_bhp_bar"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, dname in zip(axes, marks):
        for key, ls in zip(TEL_LABEL, ("-", "--")):
            for sp, col in zip(sweep["sigma_pout_bar"], ("C0", "C1", "C2")):
                ax.loglog(s_bhp, sweep["rel"][dname, key, sp], color=col, ls=ls, lw=1.3,
                          label=f"σ_pout {sp:g} bar, {TEL_LABEL[key]}")
            ax.plot(sigma_bhp_bar, marks[dname][key], "ko", ms=6, mfc="none")
    return _pair(fig, axes, list(marks), "σ of BHP [bar]", target_rel, 9)


@styled
def telemetry(sweep, realtime, marks, target_rel):
    """The relative bound against the BHP interval per delay, and along the run (:mod:`~mpdlib.analysis.identsweeps`).

    ``marks[design]``: the bound with BHP every 30 s and 30 s late.
    """
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.5))
    for ax, dname in zip(axes[:2], marks):
        for dly, col in zip(sweep["delays_s"], ("C0", "C1", "C2", "C3")):
            ax.loglog(sweep["intervals_s"], sweep["rel"][dname, dly], "o-", color=col, ms=3, lw=1.2,
                      label=f"delay {dly:g} s")
        ax.plot(30.0, marks[dname], "ko", ms=8, mfc="none")
        ax.axhline(target_rel, color="0.5", ls="-.", lw=1)
        ax.set_title(dname, fontsize=9)
        ax.set_xlabel("BHP interval [s]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel(REL_LABEL)
    axes[0].legend()
    for dly, c in realtime["curves"].items():
        axes[2].semilogy(c["t"], c["rel"], lw=1.2, label=f"delay {dly:g} s")
    axes[2].axhline(target_rel, color="0.5", ls="-.", lw=1)
    axes[2].set_xlabel("t [s]")
    axes[2].set_title(f"nominal profile, BHP every {realtime['interval_s']:g} s", fontsize=9)
    axes[2].legend()
    axes[2].grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


@styled
def ratio(sweep, plants, target_rel):
    """The relative bound against the friction-to-hydrostatic ratio (:func:`~mpdlib.analysis.identsweeps.ratio_sweep`).

    ``plants``: system -> its design plant's ratio (a fraction), marked by a vertical line.
    """
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for (dname, key), r in sweep["rel"].items():
        col = {"thesis's nominal profile": "C3", "q_in constant": "C1"}.get(dname, "C0")
        ax.loglog(sweep["ratio_pct"], r, color=col, ls="-" if key == "continuous" else "--", lw=1.3,
                  label=f"{dname}, {TEL_LABEL[key]}")
    for (system, r), col in zip(plants.items(), ("k", "0.4")):
        ax.axvline(100 * r, color=col, lw=1, ls=":")
    for system, r in plants.items():
        ax.text(100 * r, ax.get_ylim()[1], f" {system.upper()}", fontsize=8, va="top")
    ax.axhline(target_rel, color="0.5", ls="-.", lw=1)
    ax.set_xlabel("friction at 1000 l/min / hydrostatic BHP [%]")
    ax.set_ylabel(REL_LABEL)
    ax.grid(alpha=0.3, which="both")
    ax.legend(ncol=2, loc="lower left")
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- numbers in the text, metrics file
def _yes(rel, target_rel):
    return "**yes**" if rel <= target_rel else "**no**"


def final_rows(mc):
    """Rows of the bound-against-EKF table: telemetry, CRLB (true plant, EKF's walks), EKF σ, RMS and mean error."""
    return [[TEL_LABEL[k], f["crlb_plant_bar"], f["crlb_ekf_noise_bar"], f["ekf_std_bar"], f["mc_rms_bar"],
             f["mc_mean_bar"]] for k, f in mc["final"].items()]


def case_rows(cases, target_rel):
    """Rows of the designs table: name, then σ, relative σ and whether it meets the target, for both telemetries."""
    tc, td = cases["table"]["continuous"], cases["table"]["delayed"]
    return [[name, fmt(sc), f"{100 * rc:.2f} %", _yes(rc, target_rel), fmt(sd), f"{100 * rd:.2f} %",
             _yes(rd, target_rel)] for name, (sc, rc, _), (sd, rd, _) in zip(cases["names"], tc, td)]


def friction_model_rows(models, F_ref_bar):
    """Rows of the friction-models table: σ of F(1000) in bar and % of ``F_ref_bar`` and of F(1000) − F(0)."""
    return [[f, a["continuous_F1000_bar"], 100 * a["continuous_F1000_bar"] / F_ref_bar, a["continuous_increment_bar"],
             a["delayed_F1000_bar"], 100 * a["delayed_F1000_bar"] / F_ref_bar, a["delayed_increment_bar"]]
            for f, a in models.items()]


def ratio_texts(ratio, plant_ratio, high_flow_rel):
    """The sentences on the friction ratio the constant design needs and on the thesis's 20x high-flow case."""
    from mpdlib.analysis.identsweeps import CONSTANT
    nq, rc = ratio["needed_pct"][CONSTANT, "continuous"], ratio["rel"][CONSTANT, "continuous"]
    nq_txt = (f"It meets the target only from a ratio of {fmt(nq)} %, {nq / (100 * plant_ratio):.0f}× the design "
              f"plant's." if np.isfinite(nq) else
              f"It stays above the target over the whole range swept ({100 * rc.min():.1f} % at the largest).")
    hf = high_flow_rel
    hf_txt = "" if hf is None else (
        f" The thesis's section 6.2 scales every flow by 20. That raises the friction 20× and the flow changes 20×, "
        f"and the bound falls to {100 * hf['continuous']:.3f} % (continuous) and {100 * hf['delayed']:.3f} % "
        f"(delayed). Both factors, not the larger friction alone, make that case converge.")
    return nq_txt, hf_txt



def _pct(r):
    return 100.0 * r


def excitation_values(emap, line, op, priors):
    """The glued values of the excitation section: the bound without excitation, the smallest amplitudes,
    the map's spread and worst period (with the aliasing sentence) and the thesis's operating point (%)."""
    r0, a_min, thesis = line["no_excitation_rel"], line["min_amplitude_lpm"], op["point"]
    alias = ("A period of twice the sampling interval aliases: every sample falls near the same two phases of the "
             "wave, close to its zero crossings." if abs(emap["worst_period_s"] - 60.0) < 1.0 else "")
    return dict(r0_c_pct=_pct(r0["continuous"]), fric_prior_pct=_pct(priors["friction_rel"]),
                amin_c_sine=a_min["continuous", "sine"], amin_c_square=a_min["continuous", "square"],
                amin_d_sine=a_min["delayed", "sine"], amin_d_square=a_min["delayed", "square"],
                spread=emap["period_spread"], worst_period=emap["worst_period_s"],
                worst_pct=_pct(emap["worst_period_rel"]), best_pct=_pct(emap["best_period_rel"]), alias=alias,
                thesis_c_bar=thesis["continuous"]["sigma_bar"], thesis_c_pct=_pct(thesis["continuous"]["rel"]),
                thesis_d_bar=thesis["delayed"]["sigma_bar"], thesis_d_pct=_pct(thesis["delayed"]["rel"]))


def telemetry_values(tele, gate, realtime, nominal, d_sine):
    """The glued values of the telemetry section: the bound at 1, 30 s and the last interval on time, at 30 s
    with two delays, the times to the target, and with and without gating (%)."""
    tn, g = tele["rel"], gate["rel"]
    return dict(tel_1=_pct(tn[nominal, 0.0][0]), tel_30=_pct(tn[nominal, 0.0][3]), tel_last=_pct(tn[nominal, 0.0][-1]),
                last_interval=tele["intervals_s"][-1], tel_30_30=_pct(tn[nominal, 30.0][3]),
                tel_30_600=_pct(tn[nominal, 600.0][3]),
                t_cross=", ".join(f"{c['t_to_target']:g} s (delay {d:g} s)" for d, c in realtime["curves"].items()),
                gate_nom_off=_pct(g[nominal]["ungated"]), gate_nom_on=_pct(g[nominal]["gated"]),
                gate_sine_off=_pct(g[d_sine]["ungated"]), gate_sine_on=_pct(g[d_sine]["gated"]))
