"""Assemble an estimation study's components from its :class:`~mpdlib.studies.estimation.StudyConfig`.

Each function builds one component from the validated parameters; the names in
the parameters pick classes through :mod:`mpdlib.registry` only.
:func:`build_study` puts them together for :func:`mpdlib.studies.loop.simulate`,
for one run or, with ``seeds``, for a batch of design-plant runs.
"""

from collections import namedtuple

import numpy as np

from mpdlib import units
from mpdlib.estimation.fusion import DelayedFusion, horizon_steps
from mpdlib.model.friction import Q_REF
from mpdlib.noise import spawn, spawn_runs
from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE, MudState, WellParams
from mpdlib.registry import DESIGN_MODELS, ESTIMATORS, PLANTS, make_friction, resolve
from mpdlib.sensors.telemetry import SensorConfig, Telemetry
from mpdlib.studies.loop import Schedule
from mpdlib.studies.profiles import make_profile

Study = namedtuple("Study", "well model simple profile plant sensors filter fusion controller n_steps")
"""The components of one study (or batch), ready for :func:`~mpdlib.studies.loop.simulate`."""


def well(cfg):
    """Well constants (table 6.1) with this study's pump limit."""
    return WellParams.from_edge(q_max_lpm=cfg.q_max_lpm)


def initial_estimate(cfg):
    """Initial estimate (tables 6.2/6.3 unless overridden)."""
    d = THESIS_INITIAL_ESTIMATE[cfg.system]
    return MudState(h=d.h if cfg.h_est_m is None else cfg.h_est_m,
                    rho_a=d.rho_a if cfg.rho_est_kgm3 is None else cfg.rho_est_kgm3,
                    F_a=d.F_a if cfg.fa_est is None else cfg.fa_est)


def truth(cfg):
    """True initial state of the design plant (its level also starts the high-fidelity well)."""
    d = RECONSTRUCTED_TRUTH[cfg.system]
    return MudState(h=d.h if cfg.h_true_m is None else cfg.h_true_m,
                    rho_a=d.rho_a if cfg.rho_true_kgm3 is None else cfg.rho_true_kgm3,
                    F_a=d.F_a if cfg.fa_true is None else cfg.fa_true)


def friction_model(cfg):
    """The estimator's friction model."""
    bp = None if cfg.pwl_breakpoints_lpm is None else units.lpm_to_m3s(np.asarray(cfg.pwl_breakpoints_lpm, float))
    return make_friction(cfg.friction, bp)


def sensors(cfg):
    """Sensor configuration in SI (p_out every grid step)."""
    return SensorConfig(
        sigma_pout=units.bar_to_pa(cfg.sigma_pout_bar), sigma_bhp=units.bar_to_pa(cfg.sigma_bhp_bar),
        pout_interval_s=cfg.dt_s, bhp_interval_s=cfg.bhp_interval_s, bhp_delay_s=cfg.bhp_delay_s,
        bhp_min_flow=units.lpm_to_m3s(cfg.bhp_min_flow_lpm),
        pout_outages=tuple(map(tuple, cfg.pout_outages_s)), bhp_outages=tuple(map(tuple, cfg.bhp_outages_s)))


def friction_fit(cfg):
    """The friction fits of the high-fidelity well (the ``friction`` chapter's numbers)."""
    from mpdlib.analysis.frictionfit import DEFAULT_BREAKPOINTS_LPM, fit_family
    bp = DEFAULT_BREAKPOINTS_LPM if cfg.pwl_breakpoints_lpm is None else cfg.pwl_breakpoints_lpm
    return fit_family(cfg.system, breakpoints_lpm=bp)


def design_model(cfg, well_params):
    """The estimator's design model: eqs 3.2-3.7, or :class:`~mpdlib.model.compressible.CompressibleModel`.

    The compressible model's bulk modulus and thermal expansion default to the
    high-fidelity mud's (known from the mud's lab data), or to 2 GPa and no
    temperature effect against the design plant.
    """
    cls = resolve(DESIGN_MODELS, "design_model", cfg.design_model)
    fr = friction_model(cfg)
    if cfg.design_model == "incompressible":
        return cls(cfg.system, well_params, fr)
    from mpdlib.model.compressible import DEFAULT_BETA
    beta, alpha = DEFAULT_BETA, 0.0
    if cfg.plant == "wellsim":
        from mpdlib.plant.wellsim import get_mud
        mud = get_mud(cfg.system)
        beta, alpha = mud.beta, mud.alpha
    beta = beta if cfg.model_beta_pa is None else cfg.model_beta_pa
    alpha = alpha if cfg.model_alpha_per_k is None else cfg.model_alpha_per_k
    return cls(cfg.system, well_params, fr, beta=beta, tau=cfg.model_tau_s, alpha=alpha)


def _filter(cfg, model, theta0, fric_bar, q0):
    """One filter; friction std and noise are in bar at Q_REF (0 = a known, fixed friction)."""
    fr = model.friction
    est = initial_estimate(cfg).check_against(model.well)
    fixed = cfg.fric_std_rel == 0.0
    x0 = np.r_[est.h, est.rho_a, theta0]
    P0_std = np.r_[cfg.h_std_m, cfg.rho_std_kgm3, cfg.fric_std_rel * fric_bar * fr.scale]
    q_std = np.r_[cfg.q_h_m, cfg.q_rho_kgm3, (0.0 if fixed else cfg.q_fric_bar) * fr.scale]
    if cfg.design_model == "compressible":  # rho_a is the pit density, plus the bit-flow state
        from mpdlib.model.compressible import Q_BIT_NOISE, Q_BIT_STD
        x0 = model.x0(est.h, model.reference_density(est.h, est.rho_a), theta0, q0)
        P0_std, q_std = model.extend(P0_std, Q_BIT_STD), model.extend(q_std, Q_BIT_NOISE)
    sc = sensors(cfg)
    cls = resolve(ESTIMATORS, "estimator_kind", cfg.estimator_kind)
    return cls(model, x0, P0_std, q_std, sc.sigma_pout, sc.sigma_bhp, dt=cfg.dt_s, scaled=cfg.scaled)


def estimator(cfg, model, q0):
    """The filter of this study, started at main-pump flow ``q0`` (m^3/s).

    ``estimator_kind = "ekf"`` / ``"ukf"``: one augmented filter (chapter 5,
    appendix A). ``"switched"``: a :class:`~mpdlib.estimation.switched.SwitchedEKF`
    of linear-friction filters, one per band between ``switch_edges_lpm``.
    ``friction_init = "table"`` starts the friction from the thesis's F_a
    (tables 6.2/6.3); ``"fit"`` from the fit of this friction model to the
    high-fidelity well's friction curve.
    """
    est = initial_estimate(cfg)
    fric_bar = units.pa_to_bar(est.F_a * Q_REF)  # the friction's size at Q_REF, for its std
    if cfg.estimator_kind == "switched":
        from mpdlib.estimation.switched import SwitchedEKF
        edges = units.lpm_to_m3s(np.asarray(cfg.switch_edges_lpm, float))
        filters = []
        fit = friction_fit(cfg)["samples"] if cfg.friction_init == "fit" else None
        for lo, hi in zip(np.r_[0.0, edges], np.r_[edges, np.inf]):
            if fit is None:
                fa = est.F_a
            else:  # the effective linear friction at the band's middle flow
                qm = units.m3s_to_lpm(0.5 * (lo + min(hi, 2 * lo if np.isinf(hi) else hi)))
                fa = units.bar_to_pa(np.interp(qm, fit["q_lpm"], fit["friction_bar"])) / units.lpm_to_m3s(qm)
            filters.append(_filter(cfg, model, np.array([fa]), fric_bar, q0))
        return SwitchedEKF(filters, edges, q0)
    if cfg.friction_init == "fit":
        theta0 = np.asarray(friction_fit(cfg)["fits"][cfg.friction]["theta"])
    else:
        theta0 = model.friction.from_linear(est.F_a)
    return _filter(cfg, model, theta0, fric_bar, q0)


def plant(cfg, well_params, rng):
    """The plant: the design model with our reconstructed truth, or the high-fidelity well.

    The high-fidelity well's pumps take this study's ``q_max_lpm``; ``rng`` (a
    generator, or one per run) drives the design plant's flow disturbance.
    """
    cls = resolve(PLANTS, "plant", cfg.plant)
    if cfg.plant == "wellsim":
        from mpdlib.plant.wellsim import PumpSpec, WellSimConfig
        spec = PumpSpec(q_max=well_params.q_max)
        conf = WellSimConfig(main_pump=spec, extraction_pump=spec, fill_pump=spec)
        return cls(cfg.system, config=conf, n_cells=cfg.wellsim_cells, h0=truth(cfg).h)
    return cls(cfg.system, well_params, truth(cfg), rng, sigma_q=units.lpm_to_m3s(cfg.plant_sigma_q_lpm),
               sigma_rho=cfg.plant_sigma_rho_kgm3)


def build_study(cfg, cache=None, seeds=None):
    """All components of a study: one run (``seeds=None``, seed ``cfg.seed``) or a batch of design-plant runs.

    ``cache`` records the high-fidelity well once per configuration and replays
    it (:mod:`mpdlib.plant.cache`). A batch needs ``plant = "design"``,
    ``estimator_kind = "ekf"`` and ``design_model = "incompressible"``.
    """
    from mpdlib.model.simplified import SimplifiedModel
    w = well(cfg)
    profile = make_profile(cfg.flow_profile, cfg.system, w.q_max, cfg.flow_scale)
    model = design_model(cfg, w)
    simple = SimplifiedModel(cfg.system, w, friction_model(cfg))   # for the plant's friction "truth"
    filt = estimator(cfg, model, profile.at(0.0)[0])
    if seeds is None:
        rng_plant, rng_sensors = spawn(cfg.seed, 2)
    else:
        from mpdlib.estimation.batched import BatchedEKF
        rng_plant, rng_sensors = spawn_runs(seeds, 2)
        filt = BatchedEKF.from_ekf(filt, len(rng_plant))
    if cache is not None and cfg.plant == "wellsim":
        from mpdlib.plant.cache import cached
        key = (cfg.system, cfg.wellsim_cells, truth(cfg).h, cfg.flow_profile, cfg.flow_scale, cfg.q_max_lpm,
               cfg.t_end_s, cfg.dt_s)
        pl = cached(cache, key, lambda: plant(cfg, w, rng_plant))
    else:
        pl = plant(cfg, w, rng_plant)
    tel = Telemetry(sensors(cfg), cfg.dt_s, rng_sensors)
    fusion = DelayedFusion(filt, horizon_steps(cfg.bhp_delay_s, cfg.dt_s), cfg.fusion)
    n_steps = int(round(cfg.t_end_s / cfg.dt_s)) + 1
    return Study(w, model, simple, profile, pl, tel, filt, fusion, Schedule(profile, cfg.dt_s), n_steps)
