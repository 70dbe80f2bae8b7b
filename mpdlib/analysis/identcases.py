"""Single cases of the identifiability chapter: the bound against the EKF, designs and the thesis's claim.

Like :mod:`~mpdlib.analysis.identsweeps`, each function takes the chapter's
:class:`~mpdlib.analysis.identifiability.Setup` and returns plain data with a
``"metrics"`` dict for the chapter's metrics file:

* :func:`monte_carlo` -- the friction's CRLB (true plant, and with the EKF's
  random walks) against the EKF's covariance and its root-mean-square error over
  Monte-Carlo runs of :func:`~mpdlib.studies.estimation.run_study`;
* :func:`thesis_operating_point` -- the bound on the runner's nominal profile;
  :func:`priors` -- the EKF's priors and what a kg/m^3 of density is worth;
* :func:`string_friction`, :func:`standpipe` -- the drill-string and bit friction
  of the high-fidelity well and what a standpipe-pressure channel needs;
* :func:`design_cases`, :func:`case_bounds` -- the table of excitations and extra
  measurements; :func:`friction_models` -- the other friction models of chapter 4;
* :func:`tiny_prior`, :func:`ekf_bound` -- the EKF against its bound with a
  friction prior far too small, and the EKF's own bound over the full run;
* :func:`claim_holds` -- whether the thesis's "the friction is not excited" holds.

Units: edge units in and out (bar, l/min, s), as the runner's parameters.
"""

import math

import numpy as np

from mpdlib import units
from mpdlib.analysis.identifiability import TELEMETRY, evaluate, friction_bound
from mpdlib.analysis.identsweeps import check_setup, design_plant, final_rel
from mpdlib.model.friction import Q_REF
from mpdlib.params import RECONSTRUCTED_TRUTH
from mpdlib.studies.estimation import run_study
from mpdlib.studies.profiles import FlowProfile
from mpdlib.validate import check_int, check_positive


def relation(rms, bound, n_seeds):
    """Where a Monte-Carlo RMS error lies against a bound: ``"above"``, ``"within"`` or ``"below"``.

    ``"within"``: below the bound by less than twice the relative standard error
    ``1/sqrt(2 n_seeds)`` of an RMS over ``n_seeds`` runs.
    """
    if rms >= bound:
        return "above"
    se = 1 / np.sqrt(2 * n_seeds)
    return "within" if rms >= bound * (1 - 2 * se) else "below"


def monte_carlo(setup, n_seeds):
    """The bound against the EKF on the runner's nominal study, per telemetry (friction at 1000 l/min, bar).

    Parameters
    ----------
    setup : Setup
    n_seeds : int
        Monte-Carlo runs of :func:`~mpdlib.studies.estimation.run_study` per telemetry (seeds 1..n_seeds).

    Returns
    -------
    dict
        ``curves[telemetry]`` holds along the run: ``t``, the EKF's RMS error ``rms``
        and mean error ``mean`` over the seeds, the EKF's std of seed 1 ``ekf``, the
        CRLB of the true plant ``plant`` and with the EKF's random walks ``ekfq``;
        ``final[telemetry]``: their values at the horizon; ``ekf_vs_bound``: the
        largest relative difference of ``ekf`` and ``ekfq`` there; ``rms_se``: the
        relative standard error of an RMS over the runs; ``relation``: :func:`relation`
        of the RMS to the plant's bound at the horizon; ``t_first_change_s``: first
        change of ``q_in`` by more than 1 l/min (NaN if none); ``initial_error_bar``:
        the mean error (continuous BHP) halfway to it.
    """
    check_setup(setup)
    n_seeds = check_int("n_seeds", n_seeds, lo=1)
    curves, t_first = {}, math.nan
    for key, tel in TELEMETRY.items():
        runs = [run_study(seed=s, **setup.params(**tel)) for s in range(1, n_seeds + 1)]
        tab0 = runs[0].table
        err = np.array([r.table["fqref_est_bar"] - r.table["fqref_true_bar"] for r in runs])
        b_plant, b_ekf = evaluate([setup.experiment("plant", **tel), setup.experiment("ekf", **tel)])
        moved = np.abs(tab0["q_in_lpm"] - tab0["q_in_lpm"][0]) > 1.0
        t_first = float(tab0["t_s"][np.argmax(moved)]) if moved.any() else math.nan
        curves[key] = dict(t=tab0["t_s"], rms=np.sqrt(np.mean(err ** 2, axis=0)), ekf=tab0["fqref_std_bar"],
                           plant=units.pa_to_bar(b_plant.friction_std()), ekfq=units.pa_to_bar(b_ekf.friction_std()),
                           mean=err.mean(axis=0))
    final = {key: {"crlb_plant_bar": d["plant"][-1], "crlb_ekf_noise_bar": d["ekfq"][-1], "ekf_std_bar": d["ekf"][-1],
                   "mc_rms_bar": d["rms"][-1], "mc_mean_bar": d["mean"][-1], "n_seeds": n_seeds}
             for key, d in curves.items()}
    agree = max(abs(d["ekf"][-1] / d["ekfq"][-1] - 1) for d in curves.values())
    c = curves["continuous"]
    initial = float(c["mean"][int(np.searchsorted(c["t"], t_first / 2))]) if math.isfinite(t_first) else math.nan
    return {"curves": curves, "final": final, "ekf_vs_bound": agree, "rms_se": 1 / np.sqrt(2 * n_seeds),
            "relation": {k: relation(d["rms"][-1], d["plant"][-1], n_seeds) for k, d in curves.items()},
            "t_first_change_s": t_first, "initial_error_bar": initial,
            "metrics": {"monte_carlo": final, "ekf_vs_bound_rel_diff": agree}}


def thesis_operating_point(setup):
    """The bound at the horizon on the runner's nominal profile (the thesis's operating point), per telemetry.

    ``sigma_bar`` (friction at 1000 l/min), ``rel`` (relative to its true value),
    ``within_target`` and ``n_bhp`` (BHP samples over the run).
    """
    check_setup(setup)
    out = {}
    for key, tel in TELEMETRY.items():
        e = setup.experiment(**tel)
        b = evaluate([e])[0]
        rel = float(b.friction_rel()[-1])
        out[key] = {"sigma_bar": float(units.pa_to_bar(b.friction_std()[-1])), "rel": rel,
                    "within_target": bool(rel <= setup.target_rel), "n_bhp": int(np.sum(e.arrays()[2][:, 1] > 0))}
    return {"point": out, "metrics": {"thesis_operating_point": {
        k: {n: v[n] for n in ("sigma_bar", "rel", "within_target")} for k, v in out.items()}}}


def priors(setup):
    """What the density is worth against the friction: the EKF's priors and two scales of the well (edge units).

    ``rho_kgm3`` and ``friction_rel``: the EKF's prior std of the density and of the
    friction (relative to the true value); ``bhp_per_rho_bar``: the BHP of 1 kg/m^3
    of ``rho_a``, ``g (d - h_r)``; ``rho_bhp_bar``: the BHP of the density prior;
    ``rho_per_pout_kgm3``: the density that one p_out sample 1 m of level away pins,
    ``sigma_pout / (g * 1 m)``.
    """
    check_setup(setup)
    e = setup.experiment()
    w = e.ident.well
    rho = float(e.P0_std[1])
    return {"rho_kgm3": rho, "friction_rel": float(e.P0_std[2] / e.x0[2]),
            "bhp_per_rho_bar": units.pa_to_bar(w.g * (w.d - w.h_r)),
            "rho_bhp_bar": units.pa_to_bar(rho * w.g * (w.d - w.h_r)),
            "rho_per_pout_kgm3": units.bar_to_pa(setup.sigma_pout_bar) / w.g}


# --------------------------------------------------------------------------- standpipe and design cases
def string_friction(system, n_cells):
    """Drill-string and bit friction of the high-fidelity well between 0 and 1000 l/min, at the true level.

    Returns the rise of the standpipe pressure ``standpipe_rise_bar`` and of the BHP
    ``annulus_bar`` (the annulus friction), their difference ``string_bar`` and the
    linear string-and-bit friction factor ``string_fa``, Pa/(m^3/s).
    """
    from mpdlib.plant.wellsim.simulator import friction_curve

    fc = friction_curve(units.lpm_to_m3s(np.array([0.0, 1000.0])), system, h=RECONSTRUCTED_TRUTH[system].h,
                        n_cells=n_cells)
    sp, bhp = fc["p_standpipe"][1] - fc["p_standpipe"][0], fc["bhp"][1] - fc["bhp"][0]
    string_bar = units.pa_to_bar(sp - bhp)
    return {"standpipe_rise_bar": units.pa_to_bar(sp), "annulus_bar": units.pa_to_bar(bhp), "string_bar": string_bar,
            "string_fa": units.bar_to_pa(string_bar) / Q_REF}


def _largest_ok(x, r, target):
    hit = np.flatnonzero(np.asarray(r) <= target)
    return float(x[hit[-1]]) if hit.size else math.nan


def standpipe(setup, sigma_sp_bar, n_cells, period_s):
    """What a standpipe channel needs at constant ``q_in`` to meet the target.

    Parameters
    ----------
    setup : Setup
    sigma_sp_bar : float
        Noise of the standpipe pressure, bar (sampled every second, no delay).
    n_cells : int
        Control volumes of the high-fidelity well whose string friction is used (:func:`string_friction`).
    period_s : float
        Period of the held-``q_in`` profile (irrelevant to the bound; the chapter's base period).

    Returns
    -------
    dict
        The string friction of :func:`string_friction`, and the largest prior std of
        the string friction (relative, ``string_prior_rel_needed``) and of the
        density (kg/m^3, ``rho_prior_needed_kgm3``) on grids of 30 values with which
        the bound still meets the target (NaN if none).
    """
    check_setup(setup)
    sf = string_friction(setup.system, n_cells)
    flat = {"profile": setup.wave(0.0, period_s)}
    sp = dict(sigma_sp_bar=check_positive("sigma_sp_bar", sigma_sp_bar, "bar"), string_fa=sf["string_fa"])
    rels = np.geomspace(1e-3, 0.5, 30)
    r_sp = final_rel(evaluate([setup.experiment(**flat, **sp, string_std_rel=r) for r in rels], times=[setup.t_end_s]))
    rhos = np.geomspace(0.05, 30.0, 30)
    r_rho = final_rel(evaluate([setup.experiment(**flat, rho_std_kgm3=r) for r in rhos], times=[setup.t_end_s]))
    need_sp, need_rho = _largest_ok(rels, r_sp, setup.target_rel), _largest_ok(rhos, r_rho, setup.target_rel)
    return {**sf, "sigma_sp_bar": sigma_sp_bar, "string_prior_rel_needed": need_sp, "rho_prior_needed_kgm3": need_rho,
            "metrics": {"standpipe": {"string_friction_at_1000lpm_bar": sf["string_bar"],
                                      "annulus_friction_at_1000lpm_bar": sf["annulus_bar"],
                                      "sigma_sp_bar": sigma_sp_bar, "string_prior_rel_needed": need_sp},
                        "rho_prior_needed_kgm3": need_rho}}


def design_cases(setup, amplitude_lpm, period_s, sigma_sp_bar, string_fa, qout_amp_lpm=400.0, qout_period_s=1200.0):
    """The chapter's table of designs: ``[(name, run parameters)]``, the first three with ``q_in`` held.

    Held ``q_in`` with the level held, stepped (``level_steps``) and oscillated by
    ``q_out``; a sine of ``q_in``; the nominal profile; the standpipe channel with
    three priors of the string friction; a tight density prior.

    Parameters
    ----------
    setup : Setup
    amplitude_lpm, period_s : float
        The sine of ``q_in`` (l/min, s); ``period_s`` also makes the held profile.
    sigma_sp_bar, string_fa : float
        Standpipe noise (bar) and true string-and-bit friction factor (Pa/(m^3/s)).
    qout_amp_lpm, qout_period_s : float
        The ``q_out`` oscillation (l/min, s) with ``q_in`` held.
    """
    check_setup(setup)
    T, flat = setup.t_end_s, {"profile": setup.wave(0.0, period_s)}
    sp = dict(sigma_sp_bar=sigma_sp_bar, string_fa=string_fa)
    t_g = np.arange(0.0, T + 1.0)
    q_o = setup.q_mean_lpm - qout_amp_lpm * np.sin(2 * np.pi * t_g / qout_period_s)
    osc = FlowProfile(np.column_stack([t_g, np.full_like(t_g, setup.q_mean_lpm), q_o, np.zeros_like(t_g)]),
                      units.lpm_to_m3s(setup.q_max_lpm), setup.system)
    dh = float(np.max(np.abs(np.diff(setup.experiment(flow_profile="level_steps").arrays()[0].x[:, 0]).cumsum())))
    return [
        ("q_in and q_out constant", flat),
        (f"q_out steps move the level {dh:.1f} m, q_in constant (level_steps)", {"flow_profile": "level_steps"}),
        (f"q_out oscillates ±{qout_amp_lpm:g} l/min, period {qout_period_s:g} s, q_in constant", {"profile": osc}),
        (f"sine of q_in, {amplitude_lpm:g} l/min, {period_s:g} s", {"profile": setup.wave(amplitude_lpm, period_s)}),
        ("thesis's nominal profile", {}),
        ("standpipe, string friction unknown (50 % prior), q_in constant", {**flat, **sp, "string_std_rel": 0.5}),
        ("standpipe, string friction known to 5 %, q_in constant", {**flat, **sp, "string_std_rel": 0.05}),
        ("standpipe, string friction known to 1 %, q_in constant", {**flat, **sp, "string_std_rel": 0.01}),
        ("ρ_a known to 1 kg/m³ (prior), q_in constant", {**flat, "rho_std_kgm3": 1.0}),
    ]


def case_bounds(setup, cases):
    """Bound of each case at the horizon per telemetry: ``table[telemetry] = [(sigma_bar, rel, t_to_target_s)]``."""
    check_setup(setup)
    table = {}
    for key, tel in TELEMETRY.items():
        bs = [setup.experiment(**kw, **tel).run() for _, kw in cases]
        table[key] = [(units.pa_to_bar(b.friction_std()[-1]), b.friction_rel()[-1], b.time_to(setup.target_rel))
                      for b in bs]
    names = [name for name, _ in cases]
    return {"names": names, "table": table,
            "metrics": {"cases": {key: {name: {"sigma_bar": s, "rel": r, "t_to_target_s": tt}
                                        for name, (s, r, tt) in zip(names, rows)} for key, rows in table.items()}}}


# --------------------------------------------------------------------------- friction models
def friction_models(setup, names):
    """Bound (bar) on the friction at 1000 l/min and on the increment F(1000) - F(0), per friction model.

    Each model's prior is the EKF's. Besides the per-model table, returns the
    models with a constant term (all but ``"linear"``), the smallest bound on
    F(1000) among them and the largest on the increment, with continuous BHP.
    """
    check_setup(setup)
    out = {}
    for fname in names:
        row = {}
        for key, tel in TELEMETRY.items():
            b = setup.experiment(friction=fname, **tel).run(times=[setup.t_end_s])
            row[f"{key}_F1000_bar"] = float(units.pa_to_bar(b.friction_std()[-1]))
            row[f"{key}_increment_bar"] = float(units.pa_to_bar(b.friction_std(Q_REF, 0.0)[-1]))
        out[fname] = row
    const = [f for f in names if f != "linear"]
    return {"models": out, "with_constant": const,
            "min_F1000_bar": min((out[f]["continuous_F1000_bar"] for f in const), default=math.nan),
            "worst_increment_bar": max((out[f]["continuous_increment_bar"] for f in const), default=math.nan),
            "metrics": {"friction_models": out}}


# --------------------------------------------------------------------------- the EKF and the claim
def tiny_prior(setup, fric_std_rel=1e-3):
    """The EKF's final relative friction error and the EKF-noise bound with a friction prior of ``fric_std_rel``."""
    check_setup(setup)
    run = run_study(**setup.params(), fric_std_rel=fric_std_rel)
    b = setup.experiment("ekf", fric_std_rel=fric_std_rel).run()
    out = {"ekf_error_rel": float(run.metrics["fqref_err_final_rel"]), "bound_rel": float(b.friction_rel()[-1])}
    return {**out, "metrics": {"tiny_prior": out}}


def ekf_bound(setup):
    """The bound with the EKF's random walks over the runner's whole nominal run (its default length), bar."""
    check_setup(setup)
    b = friction_bound(process_noise="ekf", system=setup.system, sigma_pout_bar=setup.sigma_pout_bar,
                       sigma_bhp_bar=setup.sigma_bhp_bar)
    out = {"t_end_s": float(b.t[-1]), "sigma_bar": float(units.pa_to_bar(b.friction_std()[-1]))}
    return {**out, "metrics": {f"ekf_noise_bound_at_{out['t_end_s']:g}s_bar": out["sigma_bar"]}}


def claim_holds(setup, point, line, models):
    """Whether "the friction is not excited" holds: on the nominal profile, at constant ``q_in``, per model.

    ``point``, ``line`` and ``models`` are the results of :func:`thesis_operating_point`,
    :func:`~mpdlib.analysis.identsweeps.amplitude_line` and
    :func:`friction_models`. The claim holds where the
    bound stays above the target; ``below_amplitude_lpm`` is the sine amplitude below
    which it holds.
    """
    check_setup(setup)
    target, F_ref = setup.target_rel, design_plant(setup)["friction_bar"]
    out = {"thesis_profile": {k: bool(v["rel"] > target) for k, v in point["point"].items()},
           "constant_q_in": {k: bool(r > target) for k, r in line["no_excitation_rel"].items()},
           "models_with_constant_term": {f: bool(models["models"][f]["continuous_F1000_bar"] / F_ref > target)
                                         for f in models["with_constant"]},
           "below_amplitude_lpm": {k: line["min_amplitude_lpm"][k, "sine"] for k in TELEMETRY}}
    return {**out, "metrics": {"claim_holds": out}}
