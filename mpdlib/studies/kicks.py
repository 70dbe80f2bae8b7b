"""The kick-detection and loss-detection chapters: scenarios against the high-fidelity well, thresholds from
kick-free runs, and the detection KPIs (SPE-170756: time to detect, influx volume at detection).

For each system the chapter

1. records the kick-free cycle of the studies' profiles once (:mod:`mpdlib.studies.kickscenarios`) and runs the
   detector of :mod:`mpdlib.estimation.influx` on it with two disjoint sets of noise seeds: the **calibration**
   set sets the CUSUM threshold, the smallest on a grid whose false alarms per day stay at or below
   ``fa_per_day``; the **validation** set measures the false-alarm rate at that threshold on fresh noise;
2. records, once each, the well of every scenario (timing x size), with the zone sized against the zone-free
   well's BHP, and runs the detector on it with ``seeds`` noise realisations;
3. reports, at the threshold of step 1: the influx (loss) volume at detection, the delay from the onset, the
   fraction missed (the volume reached ``v_miss_m3`` before the alarm), and the filter's estimate of the rate
   and the volume with their std; and the ROC-like curve over the threshold.

Nothing in the threshold comes from a kick run.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.estimation.influx import (DetectorTuning, VolumeBalanceFilter, alarm_count, cusum, first_alarm,
                                      inflow_fit, peaks, tail_threshold)
from mpdlib.studies import kickscenarios as ks
from mpdlib.studies.schema import Schema, param

THRESHOLDS = np.round(np.arange(2.0, 40.01, 0.5), 6)
"""The CUSUM thresholds the calibration and the ROC-like curve scan (innovation stds)."""

STARTUP_S = 300.0
"""Kick-free runs count false alarms from this time on: before it the filters are still settling from their
initial estimate (on a rig they would have been running for hours), s."""

FA_MARGIN = 4.0
"""The threshold is set for ``fa_per_day / FA_MARGIN`` on the calibration runs. A rate fitted to two days of
data is uncertain by a factor of about two, and a Poisson count at a quarter of the target exceeds the target in
a two-day validation (3 alarms or more) with a probability of about 1.4 %."""


@dataclass(frozen=True)
class KickChapter(Schema):
    """Parameters of the kick-detection and loss-detection chapters."""

    KIND = "kick-detection"

    event: str = param("kick", "what the chapter detects: influx from a reservoir (kick) or loss to a weak zone",
                       choices=("kick", "loss"))
    systems: list = param(["agr", "ors"], "the systems to run", choices=("agr", "ors"), kind="names")
    well: str = param("thesis", "the well: a name in mpdlib/wells or a path to a well file")
    index_lpm_per_bar: list = param([10.0, 50.0], "productivity (kick) or injectivity (loss) indices of the zones",
                                    "l/min per bar", lo=0.0, hi=1000.0, lo_open=True, kind="floats")
    dp_steady_bar: list = param([1.0, 5.0], "underbalance (overbalance) of a zone the bit drills into at 1300 l/min",
                                "bar", lo=0.0, hi=100.0, lo_open=True, kind="floats")
    dp_flow_change_bar: list = param([0.5, 1.2], "the same at the new flow of a flow change (must be less than the "
                                     "BHP the change moves)", "bar", lo=0.0, hi=100.0, lo_open=True, kind="floats")
    dp_connection_bar: list = param([1.0, 3.0], "the same with the pumps off at a connection (kicks)", "bar",
                                    lo=0.0, hi=100.0, lo_open=True, kind="floats")
    seeds: int = param(10, "noise realisations per scenario well", lo=1, hi=1000)
    seed: int = param(1, "first seed of the sensor noise", lo=0)
    calibration_seeds: int = param(32, "kick-free cycles (3.4 h each) that set the threshold", lo=1, hi=1000)
    validation_seeds: int = param(32, "kick-free cycles, other noise, that measure the false-alarm rate", lo=1,
                                  hi=1000)
    fa_per_day: float = param(1.0, "false alarms per day the threshold is set for", "1/day", lo=0.0)
    sigma_pout_bar: float = param(0.05, "p_out noise std", "bar", lo=0.0, lo_open=True, hi=5.0)
    v_miss_m3: float = param(1.0, "a kick is missed when its volume reaches this before the alarm", "m^3", lo=0.0,
                             lo_open=True, hi=100.0)
    v_stop_m3: float = param(2.0, "the well is shut in (the run ends) at this influx or loss", "m^3", lo=0.0,
                             lo_open=True, hi=100.0)
    rho_influx_kgm3: float = param(1030.0, "density of the reservoir liquid at the zone (kicks)", "kg/m^3", lo=500.0,
                                   hi=2500.0)
    drift: float = param(DetectorTuning.drift, "CUSUM reference value", "innovation stds", lo=0.0, hi=10.0)
    q_h_m: float = param(DetectorTuning.q_h, "random walk of the level in the detector", "m/sqrt(s)", lo=0.0,
                         hi=1.0)
    lag_error: float = param(DetectorTuning.lag_error, "relative error of the bit-flow lag after a flow change",
                             lo=0.0, hi=5.0)
    lag_s: float = param(None, "bit-flow lag of the detector (empty: the compressible model's, thesis well only)",
                         "s", lo=0.0, lo_open=True, kind="float")
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    estimator_run: bool = param(True, "also run the chapters' estimator through a kick, without a detector")

    def __post_init__(self):
        super().__post_init__()
        if not self.systems:
            raise ValueError(f"systems = {self.systems!r}: allowed a non-empty list of 'agr', 'ors'")
        if self.v_stop_m3 <= self.v_miss_m3:
            raise ValueError(f"v_stop_m3 = {self.v_stop_m3:g} m^3 must exceed v_miss_m3 = {self.v_miss_m3:g} m^3 "
                             f"(a miss must be seen before the run ends); allowed range ({self.v_miss_m3:g}, 100]")

    def tuning(self):
        return DetectorTuning(q_h=self.q_h_m, lag_error=self.lag_error, drift=self.drift)

    def sizes(self, timing):
        """The sizes ``(index, dp)`` of a timing: every index with every pressure difference."""
        dps = {"steady": self.dp_steady_bar, "flow_change": self.dp_flow_change_bar,
               "connection": self.dp_connection_bar}[timing]
        return [(float(i), float(d)) for i in self.index_lpm_per_bar for d in dps]


class SystemRun:
    """The well, the design model and the detector's constants of one system."""

    def __init__(self, cfg, system):
        from mpdlib.model.compressible import default_tau
        from mpdlib.model.friction import Linear
        from mpdlib.model.simplified import SimplifiedModel
        from mpdlib.plant.wellsim.simulator import WellSimulator
        from mpdlib.wells import derive
        from mpdlib.wells.load import load_well
        self.cfg, self.system = cfg, system
        self.spec = load_well(cfg.well)
        self.spec.check_system(system)
        self.model = SimplifiedModel(system, self.spec.design(), Linear())
        sim = WellSimulator(system, **self.spec.wellsim_kwargs(system), n_cells=cfg.wellsim_cells,
                            h0=self.spec.level(system))
        # the zone is at the bit, where the well's BHP is the pressure its size is set against
        self.rho, self.depth, self.q_max = sim.rho_pit, sim.d, sim.config.main_pump.q_max
        if cfg.lag_s is not None:
            self.tau = cfg.lag_s
        elif derive.is_thesis_hydraulics(self.spec, system):
            self.tau = default_tau(system, sim.mud.beta)
        else:
            raise ValueError(f"lag_s = None: the bit-flow lag is known only for the thesis's well and mud, not for "
                             f"well {self.spec.name!r}; give lag_s in s (> 0)")
        self.sigma = units.bar_to_pa(cfg.sigma_pout_bar)

    def plant(self, zones=()):
        from mpdlib.plant.wellsim.plant import WellSimPlant
        kw = self.spec.wellsim_kwargs(self.system)
        kw["config"] = kw["config"].with_(zones=tuple(zones))
        return WellSimPlant(self.system, n_cells=self.cfg.wellsim_cells, h0=self.spec.level(self.system), **kw)

    def record(self, table, zones=(), v_stop=None):
        return ks.record(self.plant(zones), ks.profile(table, self.q_max, self.system), table[-1][0], 1.0, v_stop)

    def detect(self, rec, seeds):
        """The detector on a recorded well with one noise realisation per seed (see :func:`detect`)."""
        return detect(self.model, self.rho, self.tau, self.sigma, rec, seeds, self.cfg.tuning())


def detect(model, rho, tau, sigma, rec, seeds, tuning, dt=1.0, z=None):
    """Run the test's filter (no inflow) and the rate estimator over a recorded well, one run per seed.

    The p_out each run sees is the well's plus white noise of std ``sigma`` from ``default_rng(seed)`` (or ``z``,
    (N, R), the samples themselves); the pump flows are the applied rates (the flow meters read them exactly, as
    in the studies).

    Returns
    -------
    dict
        Arrays, time first: ``g_kick``, ``g_loss`` (CUSUM paths, (N, R)); ``q_x`` and ``q_x_std`` (the running
        estimate of the inflow and its std, (N, R) and (N,)); ``h`` (its level, (N, R)); ``z`` (the p_out the
        runs saw); ``x_test`` and ``h_test_std`` (the test filter's state (N, 3, R) and level std (N,), for
        :func:`~mpdlib.estimation.influx.inflow_fit`); and ``test``, that filter.
    """
    N = len(rec["t"])
    if z is None:
        noise = np.stack([np.random.default_rng(s).standard_normal(N) for s in seeds], axis=1)
        z = rec["p_out"][:, None] + sigma * noise
    R = z.shape[1]
    h0 = model.level_from_pout(z[0], rho)
    test = VolumeBalanceFilter(model, rho, tau, dt, sigma, h0, rec["q_in"][0], tuning, inflow=False)
    rate = VolumeBalanceFilter(model, rho, tau, dt, sigma, h0, rec["q_in"][0], tuning, inflow=True)
    e = np.empty((N, R))
    out = {k: np.empty((N, R)) for k in ("q_x", "h")}
    out["q_x_std"], out["h_test_std"] = np.empty(N), np.empty(N)
    out["x_test"] = np.empty((N, 3, R))
    for k in range(N):
        if k:
            u = (rec["q_in"][k], rec["q_out"][k], rec["q_fill"][k])
            test.predict(*u)
            rate.predict(*u)
        e[k] = test.update(z[k])
        rate.update(z[k])
        out["q_x"][k], out["h"][k] = rate.x[2], rate.x[0]
        out["x_test"][k] = test.x
        out["q_x_std"][k], out["h_test_std"][k] = rate.std()[2], test.std()[0]
    out["g_kick"], out["g_loss"] = cusum(e, tuning.drift)
    out["z"], out["test"] = z, test
    return out


def seeds_of(cfg, which, n):
    """Disjoint seed lists: ``which`` 0 = scenarios, 1 = calibration, 2 = validation."""
    return [cfg.seed + 100_000 * which + i for i in range(n)]


def event_keys(event):
    """Names of the recorded zone rate and volume for an event."""
    return ("q_influx", "influx_volume") if event == "kick" else ("q_loss", "loss_volume")


FIT_WINDOW_S = 3600.0
"""The inflow fit at an alarm uses the p_out of this long before the alarm (or from the run's start), s: a slow
kick may have flowed for long before the CUSUM's statistic last left zero."""


def evaluate(rec, det, event, threshold, v_miss, estimate=True):
    """Per run: onset, alarm, delay, true and estimated volume and rate at the alarm, and the verdicts.

    A run is **missed** when the volume reaches ``v_miss`` before the alarm; **undetected** when it has no alarm
    and its volume never reaches ``v_miss`` (the zone stopped flowing first). With ``estimate`` the inflow's
    rate and volume at the alarm are estimated (:func:`~mpdlib.estimation.influx.inflow_fit`) from the p_out
    of the run since :data:`FIT_WINDOW_S` before the alarm, with onsets up to a quarter of the way from the
    CUSUM's onset ``k0`` (its last zero) to the alarm.
    """
    qk, vk = event_keys(event)
    g = det["g_kick" if event == "kick" else "g_loss"]
    flowing = np.flatnonzero(rec[qk] > 0.0)
    out = []
    if flowing.size == 0:
        return out
    on = int(flowing[0])
    reach = np.flatnonzero(rec[vk] >= v_miss)
    k_miss = int(reach[0]) if reach.size else None
    sign = 1.0 if event == "kick" else -1.0
    for r in range(g.shape[1]):
        k, k0 = first_alarm(g[:, r], threshold, start=on)
        row = {"onset_s": float(rec["t"][on]), "detected": k is not None and (k_miss is None or k < k_miss),
               "final_volume_m3": float(rec[vk][-1])}
        row["missed"] = k_miss is not None and not row["detected"]
        row["undetected"] = k is None and k_miss is None
        if k is not None:
            row.update(alarm_s=float(rec["t"][k]), delay_s=float(rec["t"][k] - rec["t"][on]),
                       volume_m3=float(rec[vk][k]), rate_lpm=float(units.m3s_to_lpm(rec[qk][k])))
            if estimate:
                j = max(0, k - int(round(FIT_WINDOW_S / det["test"].dt)))
                u = np.stack([rec["q_in"][j:k + 1], rec["q_fill"][j:k + 1] - rec["q_out"][j:k + 1]], axis=1)
                fit = inflow_fit(det["test"], det["z"][j:k + 1, r], u, det["x_test"][j, :, r],
                                 float(det["h_test_std"][j]), onset_max=k0 - j + (k - k0) // 4)
                row.update(volume_est_m3=sign * fit["volume"], volume_std_m3=fit["volume_std"],
                           rate_est_lpm=float(units.m3s_to_lpm(sign * fit["rate"])),
                           rate_std_lpm=float(units.m3s_to_lpm(fit["rate_std"])),
                           onset_est_s=float(rec["t"][j + fit["onset"]]))
        out.append(row)
    return out


def summarize(rows):
    """The KPIs of a set of runs: medians over the detected (a missed run counts as infinite volume and delay)."""
    n = len(rows)
    det = [r for r in rows if r["detected"]]
    missed = sum(r["missed"] for r in rows)
    counted = det + [r for r in rows if r["missed"]]
    vol = [r["volume_m3"] for r in det] + [np.inf] * missed
    dly = [r["delay_s"] for r in det] + [np.inf] * missed
    est = [r for r in det if "volume_est_m3" in r]
    cover_v = [abs(r["volume_est_m3"] - r["volume_m3"]) <= 2 * r["volume_std_m3"] for r in est]
    cover_q = [abs(r["rate_est_lpm"] - r["rate_lpm"]) <= 2 * r["rate_std_lpm"] for r in est]
    return {"n_events": n, "n_detected": len(det), "n_missed": missed,
            "n_undetected_below_miss": sum(r["undetected"] for r in rows),
            "missed_fraction": missed / len(counted) if counted else float("nan"),
            "median_volume_at_detection_m3": float(np.median(vol)) if vol else float("nan"),
            "max_volume_at_detection_m3": float(np.max(vol)) if vol else float("nan"),
            "median_delay_s": float(np.median(dly)) if dly else float("nan"),
            "volume_est_error_median_m3": float(np.median([abs(r["volume_est_m3"] - r["volume_m3"]) for r in est]))
            if est else float("nan"),
            "volume_est_bias_median_m3": float(np.median([r["volume_est_m3"] - r["volume_m3"] for r in est]))
            if est else float("nan"),
            "max_final_volume_undetected_m3": max([r["final_volume_m3"] for r in rows if r["undetected"]] or [0.0]),
            "volume_coverage_2sigma": float(np.mean(cover_v)) if est else float("nan"),
            "rate_coverage_2sigma": float(np.mean(cover_q)) if est else float("nan")}


def calibrate(g_calib, hours, target, thresholds=THRESHOLDS, start=0):
    """The threshold for ``target`` false alarms per day on the kick-free calibration runs, and their counts.

    :func:`~mpdlib.estimation.influx.tail_threshold` at ``target / FA_MARGIN``, rounded up to the grid
    ``thresholds``; and never below the smallest grid threshold the calibration runs themselves keep at or
    below ``target / FA_MARGIN`` per day.
    """
    counts = alarm_count(g_calib, thresholds, start)
    rate = target / FA_MARGIN
    ok = np.flatnonzero(counts <= rate * hours / 24.0)
    if ok.size == 0 or target <= 0.0:
        raise ValueError(f"no threshold up to {thresholds[-1]:g} keeps the kick-free false alarms at or below "
                         f"fa_per_day / {FA_MARGIN:g} = {rate:g}; allowed: fa_per_day > 0, or a larger drift")
    h_tail, theta, h_b = tail_threshold(peaks(g_calib, start), hours / 24.0, rate)
    above = np.flatnonzero(thresholds >= max(h_tail, thresholds[ok[0]]))
    if above.size == 0:
        raise ValueError(f"the kick-free runs need a threshold of {h_tail:.1f}, above the largest of the grid "
                         f"({thresholds[-1]:g}); allowed: a larger fa_per_day or drift")
    return float(thresholds[above[0]]), counts, {"tail_theta": theta, "tail_base": h_b, "tail_threshold": h_tail}


def run_system(cfg, system, progress=None):
    """Everything of one system: kick-free calibration and validation, the scenarios, the KPIs and the ROC."""
    say = progress or (lambda s: None)
    sr = SystemRun(cfg, system)
    side = "g_kick" if cfg.event == "kick" else "g_loss"
    say(f"{system}: kick-free cycle")
    free_tab = ks.kickfree_table(system)
    free = sr.record(free_tab)
    # one pass for both sets (the gain is the same for every seed), split by columns
    g = sr.detect(free, seeds_of(cfg, 1, cfg.calibration_seeds) + seeds_of(cfg, 2, cfg.validation_seeds))[side]
    g_cal, g_val = g[:, :cfg.calibration_seeds], g[:, cfg.calibration_seeds:]
    counted = (free_tab[-1][0] - STARTUP_S) / 3600.0
    h_cal, h_val = counted * cfg.calibration_seeds, counted * cfg.validation_seeds
    start = int(STARTUP_S)
    H, counts_cal, tail = calibrate(g_cal, h_cal, cfg.fa_per_day, start=start)
    counts_val = alarm_count(g_val, THRESHOLDS, start)
    scenarios = []
    for timing in ks.TIMINGS[cfg.event]:
        sizes = cfg.sizes(timing)
        base = sr.record(ks.scenario_table(cfg.event, timing, system, ks.reference_length(timing)))
        ref = ks.reference_bhp(cfg.event, timing, base)
        for size in sizes:
            say(f"{system}: {cfg.event} at {timing}, index {size[0]:g} l/min/bar, dp {size[1]:g} bar")
            zone = ks.zone(cfg.event, timing, size, ref, sr.depth, cfg.rho_influx_kgm3)
            rec = sr.record(ks.scenario_table(cfg.event, timing, system, ks.run_length(cfg.event, timing, size)),
                            (zone,), cfg.v_stop_m3)
            det = sr.detect(rec, seeds_of(cfg, 0, cfg.seeds))
            scenarios.append({"timing": timing, "size": size, "rec": rec, "det": det})
    for s in scenarios:
        s["rows"] = evaluate(s["rec"], s["det"], cfg.event, H, cfg.v_miss_m3)
    roc = roc_curve(scenarios, cfg, counts_val, h_val)
    return {"sr": sr, "free": free, "threshold": H, "side": side, "tail": tail,
            "hours_calibration": h_cal, "hours_validation": h_val, "counts_calibration": counts_cal,
            "counts_validation": counts_val, "scenarios": scenarios, "roc": roc}


def roc_curve(scenarios, cfg, counts_val, hours_val):
    """Median volume at detection and missed fraction against the validation false alarms per day, per threshold."""
    med, miss = [], []
    for H in THRESHOLDS:
        rows = [r for s in scenarios for r in evaluate(s["rec"], s["det"], cfg.event, H, cfg.v_miss_m3, False)]
        k = summarize(rows)
        med.append(k["median_volume_at_detection_m3"])
        miss.append(k["missed_fraction"])
    return {"threshold": THRESHOLDS.tolist(), "false_alarms_per_day": (counts_val * 24.0 / hours_val).tolist(),
            "median_volume_at_detection_m3": med, "missed_fraction": miss}


ESTIMATOR_BASE = {"plant": "wellsim", "design_model": "compressible", "flow_profile": "nominal",
                  "bhp_interval_s": 30.0, "bhp_delay_s": 30.0, "t_end_s": 3000.0}
"""The estimator run through an event: the mud-pulse case of thesis 7.2 against our well, as in the studies."""

ESTIMATOR_EVENT_S = 1900.0
"""The zone opens at this time of the nominal profile, on its 1300 l/min plateau (as the sensor faults do), s."""

ESTIMATOR_SIZE = (30.0, 3.0)
"""The event of the estimator run: 30 l/min per bar, 3 bar: about 90 l/min at first."""


def estimator_runs(cfg, system, sr):
    """The chapters' estimator (no detector) on the nominal profile, without and with a zone opening at
    :data:`ESTIMATOR_EVENT_S`; and the detector on the p_out of the run with the zone.

    Returns ``{"clean": StudyResult, "event": StudyResult, "alarm_s": float or None, "zone": edge mapping}``.
    """
    from mpdlib.studies.estimation import run_study
    common = {**ESTIMATOR_BASE, "system": system, "well": cfg.well, "seed": cfg.seed,
              "wellsim_cells": cfg.wellsim_cells}
    clean = run_study(**common)
    t = clean.table["t_s"]
    bhp = float(clean.table["bhp_true_bar"][np.argmin(np.abs(t - ESTIMATOR_EVENT_S))])
    index, dp = ESTIMATOR_SIZE
    depth = sr.depth
    if cfg.event == "kick":
        zone = {"depth_m": depth, "p_res_bar": bhp + dp, "pi_lpm_per_bar": index,
                "rho_kgm3": cfg.rho_influx_kgm3, "t_open_s": ESTIMATOR_EVENT_S}
        over = {"influx_zones": [zone]}
    else:
        zone = {"depth_m": depth, "p_frac_bar": bhp - dp, "ii_lpm_per_bar": index, "t_open_s": ESTIMATOR_EVENT_S}
        over = {"loss_zones": [zone]}
    event = run_study(**common, well_overrides=over)
    tab = event.table
    rec = {"t": tab["t_s"], "q_in": units.lpm_to_m3s(tab["q_in_lpm"]), "q_out": units.lpm_to_m3s(tab["q_out_lpm"]),
           "q_fill": units.lpm_to_m3s(tab["q_fill_lpm"])}
    det = detect(sr.model, sr.rho, sr.tau, sr.sigma, rec, [cfg.seed], cfg.tuning(),
                 z=units.bar_to_pa(tab["pout_meas_bar"])[:, None])
    return {"clean": clean, "event": event, "zone": zone, "det": det}


def estimator_metrics(runs, threshold, event):
    """What the event does to the estimates: level, density and BHP, from the event to the end, against the twin."""
    out = {}
    g = runs["det"]["g_kick" if event == "kick" else "g_loss"][:, 0]
    t = runs["event"].table["t_s"]
    k, _ = first_alarm(g, threshold, start=int(np.searchsorted(t, ESTIMATOR_EVENT_S)))
    out["alarm_s"] = None if k is None else float(t[k])
    for name in ("clean", "event"):
        tab = runs[name].table
        after = tab["t_s"] >= ESTIMATOR_EVENT_S
        i0, i1 = int(np.flatnonzero(after)[0]), len(tab["t_s"]) - 1
        err = tab["bhp_est_bar"] - tab["bhp_true_bar"]
        inside = np.abs(err[after]) <= 2.0 * tab["bhp_std_bar"][after]
        out[name] = {
            "dh_true_m": float(tab["h_true_m"][i1] - tab["h_true_m"][i0]),
            "dh_est_m": float(tab["h_est_m"][i1] - tab["h_est_m"][i0]),
            "drho_true_kgm3": float(tab["rho_true_kgm3"][i1] - tab["rho_true_kgm3"][i0]),
            "drho_est_kgm3": float(tab["rho_est_kgm3"][i1] - tab["rho_est_kgm3"][i0]),
            "bhp_err_max_after_bar": float(np.nanmax(np.abs(err[after]))),
            "bhp_err_end_bar": float(err[i1]),
            "bhp_coverage_2sigma_after": float(np.mean(inside)),
            "pout_rejected_after": int(np.sum(tab.get("pout_rejected", np.zeros(len(after)))[after] > 0)),
        }
    return out


def run_chapter(cfg, progress=None):
    """Every system: :func:`run_system`, and with ``estimator_run`` the estimator through an event."""
    out = {}
    for system in cfg.systems:
        res = run_system(cfg, system, progress)
        if cfg.estimator_run:
            if progress is not None:
                progress(f"{system}: the estimator through a {cfg.event}")
            res["estimator"] = estimator_runs(cfg, system, res["sr"])
        out[system] = res
    return out


def system_metrics(res, cfg):
    """The metrics entry of one system: the issue's four KPIs first, then the rest."""
    rows = [r for s in res["scenarios"] for r in s["rows"]]
    k = summarize(rows)
    i = int(np.flatnonzero(THRESHOLDS == res["threshold"])[0])
    fa_val = res["counts_validation"][i] * 24.0 / res["hours_validation"]
    fa_cal = res["counts_calibration"][i] * 24.0 / res["hours_calibration"]
    entry = {"median_volume_at_detection_m3": k["median_volume_at_detection_m3"],
             "median_delay_s": k["median_delay_s"], "missed_fraction": k["missed_fraction"],
             "false_alarms_per_day": float(fa_val), "false_alarms_per_day_calibration": float(fa_cal),
             "threshold": res["threshold"], **res["tail"], "hours_calibration": res["hours_calibration"],
             "hours_validation": res["hours_validation"], **{key: v for key, v in k.items()
                                                             if key not in ("median_volume_at_detection_m3",
                                                                            "median_delay_s", "missed_fraction")}}
    entry["by_timing"] = {t: summarize([r for s in res["scenarios"] if s["timing"] == t for r in s["rows"]])
                          for t in ks.TIMINGS[cfg.event]}
    entry["by_scenario"] = [{"timing": s["timing"], "index_lpm_per_bar": s["size"][0], "dp_bar": s["size"][1],
                             "initial_rate_lpm": s["size"][0] * s["size"][1],
                             "final_volume_m3": float(s["rec"][event_keys(cfg.event)[1]][-1]),
                             **summarize(s["rows"])} for s in res["scenarios"]]
    entry["roc"] = res["roc"]
    if "estimator" in res:
        entry["estimator"] = {**estimator_metrics(res["estimator"], res["threshold"], cfg.event),
                              "zone": res["estimator"]["zone"]}
    return entry


def chapter_metrics(runs, cfg):
    """``{system: entry}`` (:func:`system_metrics`) and the set-up."""
    out = {system: system_metrics(res, cfg) for system, res in runs.items()}
    out["setup"] = {"event": cfg.event, "well": cfg.well, "tuning": cfg.tuning().__dict__,
                    "fa_target_per_day": cfg.fa_per_day, "v_miss_m3": cfg.v_miss_m3}
    return out
