"""Figures, tables and the summary box of the kick-detection and loss-detection chapters (:mod:`mpdlib.studies.kicks`)."""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib import units
from mpdlib.report.plotting import COLOURS, STYLE, styled
from mpdlib.report.summary import item
from mpdlib.report.tables import fmt, markdown_table
from mpdlib.studies import kicks

WORDS = {"kick": {"noun": "kick", "fluid": "influx", "index": "productivity index", "dp": "underbalance"},
         "loss": {"noun": "loss", "fluid": "loss", "index": "injectivity index", "dp": "overbalance"}}

TIMING_LABELS = {"steady": "steady drilling (1300 l/min)", "flow_change": "during a flow change",
                 "connection": "during a connection (pumps off)"}
TIMING_MARKERS = {"steady": "o", "flow_change": "s", "connection": "^"}
TIMING_SHORT = {"steady": "steady", "flow_change": "flow change", "connection": "connection"}


def secs(v):
    """A time in whole seconds for a table ('—' when there is none)."""
    return "—" if v is None or not np.isfinite(v) else f"{v:.0f}"

TARGETS = {"median_volume_at_detection_m3": 0.5, "missed_fraction": 0.0, "false_alarms_per_day": 1.0}
"""The issue's targets: median volume at detection, missed fraction (before 1 m^3), false alarms per day."""


def targets_met(entry):
    """Whether a system's entry meets the three targets of :data:`TARGETS`."""
    return (entry["median_volume_at_detection_m3"] <= TARGETS["median_volume_at_detection_m3"]
            and entry["n_missed"] == 0
            and entry["false_alarms_per_day"] <= TARGETS["false_alarms_per_day"])


def example(res):
    """The scenario of the through-an-event figure: steady timing, largest index, smallest pressure difference."""
    steady = [s for s in res["scenarios"] if s["timing"] == "steady"]
    return max(steady, key=lambda s: (s["size"][0], -s["size"][1]))


@styled
def event_figure(runs, cfg):
    """Through one event, per system: the riser level, the estimated inflow with ±2σ, and the CUSUM."""
    w = WORDS[cfg.event]
    systems = list(runs)
    fig, axes = plt.subplots(3, len(systems), figsize=(5.2 * len(systems), 7.4), sharex="col", squeeze=False,
                             layout="constrained")
    for j, system in enumerate(systems):
        res = runs[system]
        s = example(res)
        rec, det = s["rec"], s["det"]
        qk, _ = kicks.event_keys(cfg.event)
        t = rec["t"]
        sign = 1.0 if cfg.event == "kick" else -1.0
        row = s["rows"][0]
        ax = axes[0, j]
        i0 = int(np.argmin(np.abs(t - kicks.ks.T_EVENT)))
        ax.plot(t, rec["h"] - rec["h"][i0], label="truth", **STYLE["truth"])
        ax.plot(t, det["h"][:, 0] - det["h"][i0, 0], label="running estimate (first seed)", **STYLE["estimate"])
        ax.set_ylabel(f"riser level [m]\n(change since {kicks.ks.T_EVENT:g} s)")
        if row.get("alarm_s") is not None:
            ax.text(0.02, 0.52, f"at the alarm: {row['volume_m3']:.2f} m³ in the well,\nestimated "
                    f"{row['volume_est_m3']:.2f} ± {2 * row['volume_std_m3']:.2f} m³ (2σ)", transform=ax.transAxes,
                    ha="left", va="top", fontsize=8.5).set_in_layout(False)
        ax.set_title(f"{system.upper()}: {w['noun']} of {s['size'][0]:g} l/min/bar × {s['size'][1]:g} bar, "
                     f"{TIMING_LABELS[s['timing']]}")
        ax = axes[1, j]
        q_hat = units.m3s_to_lpm(sign * det["q_x"][:, 0])
        q_std = units.m3s_to_lpm(det["q_x_std"])
        ax.plot(t, units.m3s_to_lpm(rec[qk]), label=f"{w['fluid']} rate (truth)", **STYLE["truth"])
        ax.plot(t, q_hat, label="running estimate", **STYLE["estimate"])
        ax.fill_between(t, q_hat - 2 * q_std, q_hat + 2 * q_std, label="±2σ", **STYLE["band"])
        if row.get("alarm_s") is not None:
            ax.errorbar([row["alarm_s"]], [row["rate_est_lpm"]], yerr=[2 * row["rate_std_lpm"]], fmt="D",
                        color="tab:purple", ms=5, capsize=3, label="estimate at the alarm ±2σ")
        ax.set_ylabel(f"{w['fluid']} rate [l/min]")
        ax = axes[2, j]
        g = det["g_kick" if cfg.event == "kick" else "g_loss"][:, 0]
        ax.plot(t, g, color="tab:blue", lw=1.0, label="CUSUM statistic")
        ax.axhline(res["threshold"], color="k", ls="--", lw=1.0, label=f"threshold {res['threshold']:g}")
        ax.set_ylabel("CUSUM [innovation σ]")
        ax.set_xlabel("time [s]")
        for a in axes[:, j]:
            a.axvline(row["onset_s"], color="0.4", ls=":", lw=1.0, label=f"{w['fluid']} starts")
            if row.get("alarm_s") is not None:
                a.axvline(row["alarm_s"], color="tab:purple", ls="-", lw=1.0, label="alarm")
        hi = row.get("alarm_s", t[-1]) if row.get("alarm_s") is not None else t[-1]
        for a in axes[:, j]:
            a.set_xlim(max(0.0, row["onset_s"] - 400.0), min(t[-1], hi + 600.0))
        axes[2, j].set_ylim(0, max(2.5 * res["threshold"], 1.0))
    for a in axes[:, 0]:
        a.legend(loc="upper left", fontsize=8)
    return fig


@styled
def roc_figure(metrics, systems, event):
    """Median volume at detection against false alarms per day (validation runs), over the threshold."""
    w = WORDS[event]
    fig, ax = plt.subplots(figsize=(7.5, 4.4), layout="constrained")
    for system in systems:
        roc = metrics[system]["roc"]
        fa = np.asarray(roc["false_alarms_per_day"], float)
        v = np.asarray(roc["median_volume_at_detection_m3"], float)
        ax.plot(fa, v, "-", marker=".", color=COLOURS[system], label=system.upper())
        i = roc["threshold"].index(metrics[system]["threshold"])
        ax.plot(fa[i], v[i], "o", ms=9, mfc="none", mew=2, color=COLOURS[system],
                label=f"{system.upper()} at its threshold {metrics[system]['threshold']:g}")
    ax.axhline(TARGETS["median_volume_at_detection_m3"], color="0.3", ls="--", lw=1.0, label="0.5 m³")
    ax.axvline(TARGETS["false_alarms_per_day"], color="0.3", ls=":", lw=1.0, label="1 false alarm per day")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlim(left=0.0)
    ax.set_xlabel("false alarms per day (kick-free validation runs)")
    ax.set_ylabel(f"median {w['fluid']} volume at detection [m³]")
    ax.legend(fontsize=8, ncol=2)
    return fig


@styled
def size_figure(metrics, systems, event):
    """Detection delay and volume at detection against the initial rate of the zone, by timing, per system."""
    w = WORDS[event]
    fig, axes = plt.subplots(2, len(systems), figsize=(max(5.2 * len(systems), 8.0), 6.0), sharex=True, squeeze=False,
                             layout="constrained")
    for j, system in enumerate(systems):
        for sc in metrics[system]["by_scenario"]:
            if not sc["n_detected"]:
                continue
            kw = dict(marker=TIMING_MARKERS[sc["timing"]], ls="none", ms=6, color=COLOURS[system])
            x = sc["initial_rate_lpm"]
            axes[0, j].plot(x, sc["median_delay_s"], **kw)
            axes[1, j].plot(x, sc["median_volume_at_detection_m3"], **kw)
            axes[1, j].plot([x, x], [sc["median_volume_at_detection_m3"], sc["max_volume_at_detection_m3"]],
                            color=COLOURS[system], lw=1.0)
        axes[0, j].set_title(system.upper())
        axes[0, j].set_yscale("log")
        axes[0, j].set_ylabel("median delay to the alarm [s]")
        axes[1, j].axhline(TARGETS["median_volume_at_detection_m3"], color="0.3", ls="--", lw=1.0)
        axes[1, j].set_ylabel(f"{w['fluid']} volume at detection [m³]\n(median, line to the largest)")
        axes[1, j].set_xlabel(f"initial {w['fluid']} rate: {w['index']} × {w['dp']} [l/min]")
        axes[1, j].set_xscale("log")
        axes[1, j].set_ylim(bottom=0.0)
    handles = [plt.Line2D([], [], marker=TIMING_MARKERS[t], ls="none", color="0.3", label=TIMING_LABELS[t])
               for t in kicks.ks.TIMINGS[event]]
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=9)
    return fig


@styled
def estimator_figure(runs, event):
    """The chapters' estimator through the event and in its event-free twin: level, density and BHP errors."""
    w = WORDS[event]
    systems = [s for s in runs if "estimator" in runs[s]]
    fig, axes = plt.subplots(3, len(systems), figsize=(5.2 * len(systems), 7.0), sharex=True, squeeze=False,
                             layout="constrained")
    for j, system in enumerate(systems):
        er = runs[system]["estimator"]
        t0 = kicks.ESTIMATOR_EVENT_S - 600.0
        for name, style, label in (("clean", dict(color="0.5", lw=1.0), f"no {w['noun']}"),
                                   ("event", dict(color=COLOURS["estimate"], lw=1.2), f"with the {w['noun']}")):
            tab = er[name].table
            t = tab["t_s"]
            win = t >= t0
            i0 = int(np.argmin(np.abs(t - kicks.ESTIMATOR_EVENT_S)))
            for a, est, true in ((axes[0, j], "h_est_m", "h_true_m"), (axes[1, j], "rho_est_kgm3", "rho_true_kgm3")):
                e = tab[est] - tab[true]
                a.plot(t[win], (e - e[i0])[win], label=label, **style)
            e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
            axes[2, j].plot(t[win], e[win], label=label, **style)
            if name == "event":
                sd = 2 * tab["bhp_std_bar"][win]
                axes[2, j].fill_between(t[win], -sd, sd, label="±2σ", **STYLE["band"])
        for a in axes[:, j]:
            a.axvline(kicks.ESTIMATOR_EVENT_S, color="0.4", ls=":", lw=1.0, label=f"{w['fluid']} starts")
        axes[0, j].set_title(f"{system.upper()}: the estimator of chapter 7, no detector")
        axes[0, j].set_ylabel("level error [m]\n(change since the event)")
        axes[1, j].set_ylabel("ρ_a error [kg/m³]\n(change since the event)")
        axes[2, j].set_ylabel("BHP error [bar]")
        axes[2, j].set_xlabel("time [s]")
        axes[2, j].set_xlim(t0, t[-1])
    axes[0, 0].legend(fontsize=8, loc="upper left")
    axes[2, 0].legend(fontsize=8, loc="upper left")
    return fig


def kpi_table(metrics, systems):
    """The issue's four KPIs per system, with the threshold and the kick-free hours behind it."""
    head = ["system", "median volume at detection [m³]", "median delay [s]", "missed before 1 m³",
            "false alarms per day (validation)", "false alarms per day (calibration)", "threshold",
            "kick-free hours (calibration + validation)", "runs (detected / undetected, ended below 1 m³)"]
    rows = []
    for s in systems:
        m = metrics[s]
        rows.append([s.upper(), fmt(m["median_volume_at_detection_m3"]), secs(m["median_delay_s"]),
                     f"{m['n_missed']} of {m['n_events']} ({fmt(m['missed_fraction'])})",
                     fmt(m["false_alarms_per_day"]), fmt(m["false_alarms_per_day_calibration"]),
                     fmt(m["threshold"]), f"{m['hours_calibration']:.1f} + {m['hours_validation']:.1f}",
                     f"{m['n_detected']} / {m['n_undetected_below_miss']}"])
    return markdown_table(head, rows)


def scenario_table(metrics, system, event):
    """Per scenario: size, initial rate, detected runs, median delay and volume, and the estimate's quality."""
    w = WORDS[event]
    head = ["timing", "index × dp [l/min/bar × bar]", "initial rate [l/min]", "detected", "median delay [s]",
            "volume at alarm: median / largest [m³]", f"{w['fluid']} in the run [m³]", "estimate within ±2σ"]
    rows = []
    for sc in metrics[system]["by_scenario"]:
        rows.append([TIMING_SHORT[sc["timing"]], f"{fmt(sc['index_lpm_per_bar'])} × {fmt(sc['dp_bar'])}",
                     fmt(sc["initial_rate_lpm"]), f"{sc['n_detected']} of {sc['n_events']}",
                     secs(sc["median_delay_s"]),
                     f"{fmt(sc['median_volume_at_detection_m3'])} / {fmt(sc['max_volume_at_detection_m3'])}",
                     fmt(sc["final_volume_m3"]), fmt(sc["volume_coverage_2sigma"])])
    return markdown_table(head, rows)


def estimator_table(metrics, systems, event):
    """What the event does to the estimator: the level and density moves, estimated against true, and the BHP."""
    w = WORDS[event]
    head = ["system", "run", "level change: true / estimated [m]", "ρ_a change: true / estimated [kg/m³]",
            "largest BHP error after [bar]", "BHP within ±2σ after", "detector alarm [s]"]
    rows = []
    for s in systems:
        e = metrics[s].get("estimator")
        if e is None:
            continue
        for name, label in (("clean", f"no {w['noun']}"), ("event", f"with the {w['noun']}")):
            r = e[name]
            rows.append([s.upper(), label, f"{r['dh_true_m']:.2f} / {r['dh_est_m']:.2f}",
                         f"{r['drho_true_kgm3']:.2f} / {r['drho_est_kgm3']:.2f}", fmt(r["bhp_err_max_after_bar"]),
                         fmt(r["bhp_coverage_2sigma_after"]),
                         (secs(e["alarm_s"]) if e["alarm_s"] is not None else "none") if name == "event" else "–"])
    return markdown_table(head, rows)


def summary_items(metrics, systems, event):
    """The chapter's summary box: the KPIs against the targets, per system, and what the estimator does."""
    w = WORDS[event]
    found, met = [], []
    for s in systems:
        m = metrics[s]
        met.append(targets_met(m))
        found.append(f"{s.upper()}: median volume at detection {m['median_volume_at_detection_m3']:.2f} m³ after "
                     f"{m['median_delay_s']:.0f} s (median), {m['n_missed']} of {m['n_events']} missed, "
                     f"{m['false_alarms_per_day']:.2f} false alarms per day on {m['hours_validation']:.0f} h of fresh "
                     f"kick-free noise")
    undetected = ", ".join(f"{s.upper()} {metrics[s]['n_undetected_below_miss']} (largest "
                           f"{metrics[s]['max_final_volume_undetected_m3']:.2f} m³)" for s in systems)
    verdict = ("targets met" + (" in both systems" if len(systems) > 1 else "") if all(met) else
               "targets not met in " + ", ".join(s.upper() for s, ok in zip(systems, met) if not ok))
    items = [item(
        f"{w['fluid'].capitalize()} is not simulated and should be investigated; chapter 2: the riser volume "
        f"shows it. "
        f"Targets: median {w['fluid']} volume at detection ≤ 0.5 m³, none missed before 1 m³, at most one false "
        f"alarm per day, the threshold set on kick-free runs",
        "; ".join(found), verdict, "our high-fidelity well",
        f"The threshold comes from other kick-free runs than those that measure the false alarms. Runs that ended "
        f"undetected below 1 m³, the zone having stopped flowing: {undetected}.", section="9.2")]
    est = [(s, metrics[s]["estimator"]) for s in systems if "estimator" in metrics[s]]
    if est:
        parts = [f"{s.upper()}: level {e['event']['dh_true_m'] - e['clean']['dh_true_m']:+.2f} m true against "
                 f"{e['event']['dh_est_m'] - e['clean']['dh_est_m']:+.2f} m estimated, ρ_a "
                 f"{e['event']['drho_est_kgm3'] - e['clean']['drho_est_kgm3']:+.2f} kg/m³ estimated against "
                 f"{e['event']['drho_true_kgm3'] - e['clean']['drho_true_kgm3']:+.2f} true; largest BHP error "
                 f"{e['event']['bhp_err_max_after_bar']:.2f} bar, inside ±2σ "
                 f"{100 * e['event']['bhp_coverage_2sigma_after']:.0f} % of the time" for s, e in est]
        miss = max(abs((e["event"]["dh_est_m"] - e["clean"]["dh_est_m"])
                       - (e["event"]["dh_true_m"] - e["clean"]["dh_true_m"])) for _, e in est)
        items.append(item(
            f"Does the estimator of chapters 5-7 (no detector) absorb a {w['noun']} into its density state?",
            "; ".join(parts) + " (changes from the event to the end, against the event-free twin)",
            f"yes, in part: its density moves and its level misses the true change by up to {miss:.1f} m"
            if miss > 0.5 else "no: its level takes the change",
            "our high-fidelity well", "BHP every 30 s, 30 s late; the compressible design model; the live-data "
            "guard on, as in every single run."))
    return items


def intro(cfg):
    """What the chapter does and why this detector (Markdown; true for any parameters)."""
    w = WORDS[cfg.event]
    what = ("fluid from a reservoir zone enters the annulus (a kick)" if cfg.event == "kick"
            else "mud leaves the annulus into a weak zone (a loss)")
    return (
        f"Thesis section 9.2 leaves influx and loss out of its simulations; chapter 2 says the dual-gradient "
        f"riser makes them \"relatively easy to detect ... by monitoring the volume of the riser fluid\". Here "
        f"{what} in our high-fidelity well (`mpdlib.plant.wellsim.zones`: a zone at the bit with a {w['index']}, "
        f"{'the reservoir liquid tracked through the annulus' if cfg.event == 'kick' else 'the annulus fluid leaving at its own density'}, "
        f"mass conserved to round-off), and the rig has what it has: the pump flows, p_out every second "
        f"(σ = {cfg.sigma_pout_bar:g} bar) and mud-pulse BHP.\n\n"
        "**The detector** (`mpdlib.estimation.influx`) watches the riser level. A linear Kalman filter (filterpy) "
        "carries the level, the return flow with the well's bit-flow lag, and the hypothesis of no influx and no "
        "loss; a two-sided CUSUM (Page's test) runs on its normalised p_out innovations. Why not the BHP: it comes "
        "30 s late, every 30 s, and not at all below 400 l/min, so at a connection, when a kick is most likely, "
        "it is silent; p_out sees the level every second in both systems. Why not an inflow state in the "
        "augmented EKF alone: the EKF's density state shares the level's signal (see the last section), while "
        "the level filter has no density to hide a kick in. At an alarm a second estimate, fitted to the p_out of "
        "the hour before it (a ramp from an unknown onset, and the lag's error after each flow change), gives "
        "the rate and the volume with their std, the onset's uncertainty included.\n\n"
        f"**The threshold** comes from kick-free runs only: the studies' profiles (nominal, high flow, level "
        f"steps, nominal: flow steps, ramps and a connection) strung into a 3.4 h cycle, recorded once per system "
        f"and replayed with {cfg.calibration_seeds} noise seeds (the first {kicks.STARTUP_S:g} s of each, while the "
        f"filters settle, not counted). The CUSUM's excursion peaks have an exponential tail; fitted to their 20 "
        f"largest, it gives the threshold for {cfg.fa_per_day / kicks.FA_MARGIN:g} false alarms per day (a margin "
        f"of {kicks.FA_MARGIN:g} on the target of {cfg.fa_per_day:g}), and {cfg.validation_seeds} other seeds "
        f"measure the false-alarm rate at that threshold. Then every scenario well (timing × size, each recorded once) is replayed with "
        f"{cfg.seeds} seeds. A {w['noun']} is missed when its volume reaches {cfg.v_miss_m3:g} m³ before the alarm; "
        f"a run ends (the well is shut in) at {cfg.v_stop_m3:g} m³.")


def roc_text(metrics, systems, event):
    """The trade-off the ROC-like curve shows, with the chosen thresholds' numbers."""
    w = WORDS[event]
    parts = []
    for s in systems:
        m = metrics[s]
        roc = m["roc"]
        i = roc["threshold"].index(m["threshold"])
        lower = [j for j in range(i) if roc["false_alarms_per_day"][j] > m["false_alarms_per_day"]]
        if lower:
            j = lower[-1]
            more = (f"; the next lower threshold with more false alarms, {roc['threshold'][j]:g}, gives "
                    f"{roc['false_alarms_per_day'][j]:.2f} per day for a median of "
                    f"{roc['median_volume_at_detection_m3'][j]:.2f} m³")
        else:
            more = ""
        parts.append(f"{s.upper()}: threshold {m['threshold']:g}, {m['false_alarms_per_day']:.2f} false alarms per "
                     f"day, median {w['fluid']} volume at detection {m['median_volume_at_detection_m3']:.2f} m³"
                     f"{more}")
    return ("A lower threshold buys a smaller volume at detection with more false alarms. " + "; ".join(parts) + ".")


def estimator_text(metrics, systems, event):
    """What the event does to the estimator of chapters 5-7, in numbers."""
    w = WORDS[event]
    parts = []
    for s in systems:
        e = metrics[s].get("estimator")
        if e is None:
            continue
        ev, cl = e["event"], e["clean"]
        share = ev["dh_est_m"] - cl["dh_est_m"]
        true = ev["dh_true_m"] - cl["dh_true_m"]
        ratio = share / true if abs(true) > 1e-6 else float("nan")
        took = ("" if not np.isfinite(ratio) else " (the other way)" if ratio < 0.0 else
                f" ({ratio:.0f} times as far)" if ratio >= 3.0 else f" ({100 * ratio:.0f} % of it)")
        parts.append(f"In {s.upper()} the {w['noun']} moves the level {true:+.2f} m against the event-free twin; the "
                     f"estimator's level moves {share:+.2f} m{took} and its density "
                     f"{ev['drho_est_kgm3'] - cl['drho_est_kgm3']:+.2f} "
                     f"kg/m³, while the true mean density moves {ev['drho_true_kgm3'] - cl['drho_true_kgm3']:+.2f} kg/m³. "
                     f"Its largest BHP error after the event is {ev['bhp_err_max_after_bar']:.2f} bar (without the "
                     f"event {cl['bhp_err_max_after_bar']:.2f} bar), and the true BHP is inside its ±2σ "
                     f"{100 * ev['bhp_coverage_2sigma_after']:.0f} % of the time (without the event "
                     f"{100 * cl['bhp_coverage_2sigma_after']:.0f} %).")
    return (f"The estimator of chapter 7 has no {w['fluid']} in its model: given p_out and BHP, it can explain a "
            f"level that moves against the pumps as a level change or as a density change. "
            + " ".join(parts) + " The earlier chapters' claims of a BHP estimate whose ±2σ holds rest on runs "
            "without an event; the numbers above say how far they carry through one.")
