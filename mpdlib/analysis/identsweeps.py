"""Sweeps of the friction's Cramér–Rao bound for the identifiability chapter.

Each function takes the chapter's :class:`~mpdlib.analysis.identifiability.Setup`
(the base study and the question: the friction at 1000 l/min known to within
``target_rel`` after ``t_end_s``) and returns plain data: arrays of the real-time
bound at the horizon, relative to the true friction at 1000 l/min, over a grid,
with what the chapter reads off them and a ``"metrics"`` dict for the chapter's
metrics file. The bounds are those of the true design plant (process noise
``"plant"``, prior the EKF's initial covariance) under both telemetries of
:data:`~mpdlib.analysis.identifiability.TELEMETRY`:

* :func:`excitation_map` -- a sinusoidal ``q_in`` over amplitude and period;
* :func:`amplitude_line` -- sine and square wave over the amplitude, with the
  smallest amplitude that meets the target (:func:`smallest_amplitude`) and the
  straight-line-fit estimate of the bound;
* :func:`noise_sweep`, :func:`telemetry_sweep`, :func:`gating`,
  :func:`realtime_curves` -- sensor noise, BHP interval and delay, flow gating;
* :func:`ratio_sweep`, :func:`high_flow` -- friction against hydrostatic pressure.

Units: edge units in and out (bar, l/min, s), as the runner's parameters.
"""

import math

import numpy as np

from mpdlib import units
from mpdlib.analysis.identifiability import EXCITATIONS, TELEMETRY, Setup, evaluate
from mpdlib.model.friction import Q_REF
from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE
from mpdlib.validate import check_real

NOMINAL = "thesis's nominal profile"
"""Name of the design that keeps the runner's nominal flow profile."""

CONSTANT = "q_in constant"
"""Name of the design that holds ``q_in`` at the mean flow."""


def check_setup(setup):
    """Return ``setup`` if it is a :class:`~mpdlib.analysis.identifiability.Setup`, else refuse it."""
    if not isinstance(setup, Setup):
        raise ValueError(f"setup = {setup!r} must be a mpdlib.analysis.identifiability.Setup")
    return setup


def final_rel(bounds):
    """Relative friction bound at the last time of each :class:`~mpdlib.analysis.bounds.Bound`, array."""
    return np.array([b.friction_rel()[-1] for b in bounds])


def design_plant(setup, system=None):
    """Friction at 1000 l/min against the hydrostatic BHP of a design plant (eq. 3.4/3.7), bar.

    ``system`` defaults to the setup's. Returns ``friction_bar``, ``hydrostatic_bar``,
    ``ratio`` and, for the setup's own system, the chapter's ``"metrics"``.
    """
    check_setup(setup)
    system = system or setup.system
    tr = RECONSTRUCTED_TRUTH[system]
    F = units.pa_to_bar(tr.F_a * Q_REF)
    hyd = units.pa_to_bar(setup.design_model(system).hydrostatic_bhp(np.array([tr.h, tr.rho_a, tr.F_a])))
    out = {"friction_bar": F, "hydrostatic_bar": hyd, "ratio": F / hyd}
    out["metrics"] = {"t_id_s": setup.t_end_s, "target_rel": setup.target_rel, "friction_at_1000lpm_true_bar": F,
                      "hydrostatic_bhp_bar": hyd, "friction_to_hydrostatic": F / hyd}
    return out


def designs(setup, amplitude_lpm, period_s, constant=False):
    """The flow designs of the noise, telemetry and ratio sweeps: name -> run parameters.

    The runner's nominal profile (:data:`NOMINAL`) and a sine of ``q_in`` of
    ``amplitude_lpm`` and ``period_s``; with ``constant``, also ``q_in`` held
    (:data:`CONSTANT`).
    """
    check_setup(setup)
    sine = f"sine {amplitude_lpm:g} l/min, {period_s:g} s"
    out = {NOMINAL: {}, sine: {"profile": setup.wave(amplitude_lpm, period_s)}}
    if constant:
        out[CONSTANT] = {"profile": setup.wave(0.0, period_s)}
    return out


# --------------------------------------------------------------------------- (a) flow excitation
def excitation_map(setup, amplitudes_lpm, periods_s):
    """Relative bound for a sinusoidal ``q_in`` (level held) over amplitude x period.

    Parameters
    ----------
    setup : Setup
    amplitudes_lpm, periods_s : array_like
        Amplitudes (l/min) and periods (s) of the sine about ``setup.q_mean_lpm``.

    Returns
    -------
    dict
        ``rel``: telemetry -> array ``(n_amp, n_period)``; ``period_spread``: the
        largest ratio of a bound to the best one of its amplitude (continuous BHP);
        ``worst_period_s``, ``worst_period_rel``, ``best_period_rel``: with the
        delayed BHP at the largest amplitude, the worst period, its bound and the
        bound at the best period.
    """
    check_setup(setup)
    amps, periods = np.asarray(amplitudes_lpm, float), np.asarray(periods_s, float)
    rel = {}
    for key, tel in TELEMETRY.items():
        bs = evaluate([setup.experiment(profile=setup.wave(a, p), **tel) for a in amps for p in periods],
                      times=[setup.t_end_s])
        rel[key] = final_rel(bs).reshape(amps.size, periods.size)
    g_c, g_d = rel["continuous"], rel["delayed"]
    j = int(np.argmax(g_d[-1]))
    return {"amplitudes_lpm": amps, "periods_s": periods, "rel": rel,
            "period_spread": float(np.nanmax(g_c / g_c.min(axis=1, keepdims=True))),
            "worst_period_s": float(periods[j]), "worst_period_rel": float(g_d[-1, j]),
            "best_period_rel": float(g_d[-1].min())}


def smallest_amplitude(amplitudes, rel, target):
    """Smallest amplitude at which ``rel`` (falling with the amplitude) meets ``target``.

    Log-log interpolation between the last amplitude above the target and the first
    at or below it; the first amplitude if it already meets it; NaN if none does.
    """
    a, r = np.asarray(amplitudes, float), np.asarray(rel, float)
    hit = np.flatnonzero(r <= target)
    if hit.size and hit[0] > 0:
        i = hit[0]
        return float(np.exp(np.interp(np.log(target), np.log([r[i], r[i - 1]]),
                                      np.log([max(a[i], 1e-9), max(a[i - 1], 1e-9)]))))
    return float(a[hit[0]]) if hit.size else math.nan


def amplitude_line(setup, amplitudes_lpm, period_s):
    """Relative bound against the amplitude of a sine and a square wave of ``q_in`` (level held).

    Parameters
    ----------
    setup : Setup
    amplitudes_lpm : array_like
        Amplitudes, l/min; the first must be 0 (``q_in`` held: the bound without excitation).
    period_s : float
        Period of both waves, s.

    Returns
    -------
    dict
        ``rel[(telemetry, kind)]``: the bound per amplitude; ``no_excitation_rel``;
        ``min_amplitude_lpm[(telemetry, kind)]``: the smallest amplitude that meets
        the target (:func:`smallest_amplitude`); ``n_bhp``: BHP samples per run;
        ``line_fit[telemetry]``: for the nonzero amplitudes, the straight-line-fit
        estimate ``sigma_BHP q_ref / (rms(q_in - mean) sqrt(N_BHP))`` of the sine's
        bound (a regression of BHP on ``q_in`` with the intercept free), relative.
    """
    check_setup(setup)
    amps = np.asarray(amplitudes_lpm, float)
    if amps.ndim != 1 or amps.size < 2 or amps[0] != 0.0:
        raise ValueError(f"amplitudes_lpm = {amps.tolist()} must start with 0 l/min (q_in held) and have at "
                         f"least one more amplitude")
    rel, a_min, n_bhp = {}, {}, {}
    for key, tel in TELEMETRY.items():
        for kind in EXCITATIONS:
            exps = [setup.experiment(profile=setup.wave(a, period_s, kind), **tel) for a in amps]
            rel[key, kind] = final_rel(evaluate(exps, times=[setup.t_end_s]))
            a_min[key, kind] = smallest_amplitude(amps, rel[key, kind], setup.target_rel)
            n_bhp[key] = int(np.sum(exps[0].arrays()[2][:, 1] > 0))
    r0 = {key: float(rel[key, "sine"][0]) for key in TELEMETRY}
    F_ref_bar = design_plant(setup)["friction_bar"]
    rms = amps[1:] / np.sqrt(2)
    line_fit = {key: setup.sigma_bhp_bar * 1000.0 / (rms * np.sqrt(n)) / F_ref_bar for key, n in n_bhp.items()}
    return {"amplitudes_lpm": amps, "period_s": period_s, "rel": rel, "min_amplitude_lpm": a_min,
            "no_excitation_rel": r0, "n_bhp": n_bhp, "line_fit": line_fit,
            "metrics": {"no_excitation_rel": r0, "min_amplitude_period_s": period_s,
                        "min_amplitude_lpm": {f"{k}_{kind}": v for (k, kind), v in a_min.items()}}}


# --------------------------------------------------------------------------- (b) measurement noise
def noise_sweep(setup, designs, sigma_bhp_bar, sigma_pout_bar, focus):
    """Relative bound against the BHP noise for several p_out noises, per design and telemetry.

    Parameters
    ----------
    setup : Setup
    designs : dict
        Name -> run parameters (:func:`designs`).
    sigma_bhp_bar : array_like
        BHP noise levels, bar (at least four).
    sigma_pout_bar : sequence of float
        p_out noise levels, bar; must hold the setup's.
    focus : str
        The design whose slope and p_out effect go into the metrics.

    Returns
    -------
    dict
        ``rel[(design, telemetry, sigma_pout)]`` over ``sigma_bhp_bar``; per design,
        ``slope`` (log-log slope over the four noisiest BHP levels, continuous BHP,
        the setup's p_out noise) and ``pout_effect`` (bound at the largest over the
        smallest p_out noise at the middle BHP noise ``mid_sigma_bhp_bar``).
    """
    check_setup(setup)
    s_bhp, s_pout = np.asarray(sigma_bhp_bar, float), list(sigma_pout_bar)
    if setup.sigma_pout_bar not in s_pout or focus not in designs or s_bhp.size < 4:
        raise ValueError(f"sigma_pout_bar = {s_pout} must hold the setup's {setup.sigma_pout_bar:g} bar, focus = "
                         f"{focus!r} must be one of {list(designs)}, and sigma_bhp_bar needs at least 4 values")
    rel = {}
    for dname, dkw in designs.items():
        for key, tel in TELEMETRY.items():
            for sp in s_pout:
                rel[dname, key, sp] = final_rel(evaluate(
                    [setup.experiment(sigma_bhp_bar=sb, sigma_pout_bar=sp, **dkw, **tel) for sb in s_bhp],
                    times=[setup.t_end_s]))
    mid = s_bhp.size // 2
    slope = {d: float(np.polyfit(np.log(s_bhp[-4:]), np.log(rel[d, "continuous", setup.sigma_pout_bar][-4:]), 1)[0])
             for d in designs}
    effect = {d: float(rel[d, "continuous", s_pout[-1]][mid] / rel[d, "continuous", s_pout[0]][mid]) for d in designs}
    return {"sigma_bhp_bar": s_bhp, "sigma_pout_bar": s_pout, "rel": rel, "slope": slope, "pout_effect": effect,
            "mid_sigma_bhp_bar": float(s_bhp[mid]),
            "metrics": {"noise": {"slope_vs_sigma_bhp": slope[focus],
                                  f"pout_{s_pout[-1]:g}_over_{s_pout[0]:g}_at_mid_sigma_bhp": effect[focus]}}}


def base_case(setup, design):
    """Relative bound at the horizon of one design (run parameters) with each telemetry."""
    check_setup(setup)
    return {key: float(final_rel([setup.experiment(**design, **tel).run(times=[setup.t_end_s])])[0])
            for key, tel in TELEMETRY.items()}


# --------------------------------------------------------------------------- (c) telemetry
def telemetry_sweep(setup, designs, intervals_s, delays_s):
    """Real-time relative bound against the BHP interval, for several delays.

    Parameters
    ----------
    setup : Setup
    designs : dict
        Name -> run parameters (:func:`designs`).
    intervals_s, delays_s : sequence of float
        BHP sampling intervals and delays, s (whole multiples of the grid step).

    Returns
    -------
    dict
        ``rel[(design, delay)]``: the bound per interval.
    """
    check_setup(setup)
    intervals = np.asarray(intervals_s, float)
    rel = {}
    for dname, dkw in designs.items():
        for dly in delays_s:
            rel[dname, dly] = final_rel(evaluate([setup.experiment(bhp_interval_s=iv, bhp_delay_s=dly, **dkw)
                                                  for iv in intervals], times=[setup.t_end_s]))
    return {"intervals_s": intervals, "delays_s": list(delays_s), "rel": rel,
            "metrics": {"telemetry": {d: {f"delay_{dl:g}s": dict(zip([f"{i:g}s" for i in intervals],
                                                                      map(float, rel[d, dl])))
                                          for dl in delays_s} for d in designs}}}


def gating(setup, designs, min_flow_lpm=400.0):
    """Relative bound with the delayed BHP sent always, and only when ``q_in >= min_flow_lpm``."""
    check_setup(setup)
    check_real("min_flow_lpm", min_flow_lpm, lo=0.0, unit="l/min")
    rel = {d: final_rel(evaluate([setup.experiment(**TELEMETRY["delayed"], bhp_min_flow_lpm=g, **dkw)
                                  for g in (0.0, min_flow_lpm)], times=[setup.t_end_s]))
           for d, dkw in designs.items()}
    out = {d: {"ungated": float(r[0]), "gated": float(r[1])} for d, r in rel.items()}
    return {"rel": out, "metrics": {f"gating_{min_flow_lpm:g}lpm": out}}


def realtime_curves(setup, delays_s=(0.0, 30.0, 120.0), interval_s=30.0):
    """Real-time relative bound along the nominal profile, BHP every ``interval_s``, per delay.

    ``curves[delay]`` holds ``t`` (s), ``rel`` and ``t_to_target`` (the first time
    after which the bound stays at or below the target; NaN if never).
    """
    check_setup(setup)
    curves = {}
    for dly in delays_s:
        b = setup.experiment(bhp_interval_s=interval_s, bhp_delay_s=dly).run()
        curves[dly] = {"t": b.t, "rel": b.friction_rel(), "t_to_target": b.time_to(setup.target_rel)}
    return {"curves": curves, "interval_s": interval_s,
            "metrics": {"time_to_target_s": {f"interval_{interval_s:g}s_delay_{d:g}s": c["t_to_target"]
                                             for d, c in curves.items()}}}


# --------------------------------------------------------------------------- (d) friction against hydrostatic
def ratio_sweep(setup, designs, scales):
    """Relative bound against the friction-to-hydrostatic ratio (eq. 3.4/3.7).

    Parameters
    ----------
    setup : Setup
    designs : dict
        Name -> run parameters (:func:`designs`).
    scales : array_like
        Factors on the true and the initial ``F_a`` (the prior scales with the latter).

    Returns
    -------
    dict
        ``ratio_pct``: the ratio of each scale (friction at 1000 l/min over the
        hydrostatic BHP, %); ``rel[(design, telemetry)]``: the bound per scale;
        ``needed_pct[(design, telemetry)]``: the smallest ratio of the grid that
        meets the target (NaN if none).
    """
    check_setup(setup)
    scales = np.asarray(scales, float)
    truth, est0 = RECONSTRUCTED_TRUTH[setup.system], THESIS_INITIAL_ESTIMATE[setup.system]
    ratio0 = design_plant(setup)["ratio"]
    rel, need = {}, {}
    for dname, dkw in designs.items():
        for key, tel in TELEMETRY.items():
            rel[dname, key] = r = final_rel(evaluate(
                [setup.experiment(fa_true=s * truth.F_a, fa_est=s * est0.F_a, **dkw, **tel) for s in scales],
                times=[setup.t_end_s]))
            hit = np.flatnonzero(r <= setup.target_rel)
            need[dname, key] = float(100 * scales[hit[0]] * ratio0) if hit.size else math.nan
    return {"scales": scales, "ratio_pct": 100 * scales * ratio0, "rel": rel, "needed_pct": need,
            "metrics": {"ratio_sweep": {f"{d} | {k}": dict(zip([f"{s:.3g}" for s in scales * ratio0], map(float, r)))
                                        for (d, k), r in rel.items()},
                        "ratio_needed_pct": {f"{d} | {k}": v for (d, k), v in need.items()}}}


def high_flow(setup, flow_scale=20.0, q_max_lpm=40000.0):
    """Relative bound on the nominal profile with every flow scaled (thesis 6.2), per telemetry.

    ``rel`` is None, with the reason in ``message``, when the level would leave the riser.
    """
    check_setup(setup)
    rel, msg = None, ""
    try:
        rel = {key: float(setup.experiment(flow_scale=flow_scale, q_max_lpm=q_max_lpm, **tel).run().friction_rel()[-1])
               for key, tel in TELEMETRY.items()}
    except ValueError as exc:  # the level would leave the riser on a shorter or different profile
        msg = str(exc)
    return {"rel": rel, "message": msg, "metrics": {f"high_flow_x{flow_scale:g}_rel": rel}}
