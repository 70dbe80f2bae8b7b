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
from mpdlib.estimation.processnoise import FlowNoise
from mpdlib.model.friction import Q_REF, WithBias
from mpdlib.noise import spawn, spawn_runs
from mpdlib.registry import DESIGN_MODELS, ESTIMATORS, PLANTS, make_friction, resolve
from mpdlib.sensors.telemetry import SensorConfig, Telemetry
from mpdlib.studies.loop import Schedule
from mpdlib.studies.profiles import make_profile
from mpdlib.wells import derive
from mpdlib.wells.load import load_well

LOW_FLOW_LPM = 400.0
"""The thesis's split between low and normal flow (section 7.2.1), l/min: below it the model-error state's
random walk of ``flow_bias`` is larger (:class:`~mpdlib.estimation.processnoise.FlowNoise`)."""

THESIS_PUMP_LIMIT_LPM = 2000.0
"""The pump limit the reconstructed profiles were written for (table 6.1), l/min."""

Study = namedtuple("Study", "well model simple profile plant sensors filter fusion controller n_steps")
"""The components of one study (or batch), ready for :func:`~mpdlib.studies.loop.simulate`."""


def well_spec(cfg):
    """The study's well (:mod:`mpdlib.wells`): its ``well`` with its ``well_overrides``."""
    return load_well(cfg.well, cfg.well_overrides)


def well(cfg):
    """The design model's well constants (table 6.1 form) from the study's well; ``q_max_lpm`` overrides the pumps."""
    return well_spec(cfg).design(cfg.q_max_lpm)


def initial_estimate(cfg, p_out0=None):
    """Initial estimate: the study's overrides, else the well's (tables 6.2/6.3 for the thesis's well).

    A well without an estimate in its file derives the level from ``p_out0`` (the
    plant's p_out at the start, Pa) by eq. 3.3/3.6 (:mod:`mpdlib.wells.derive`).
    """
    from mpdlib.model.friction import Linear
    from mpdlib.model.simplified import SimplifiedModel
    eq33 = SimplifiedModel(cfg.system, well(cfg), Linear())
    return derive.initial_estimate(well_spec(cfg), cfg.system, p_out0, eq33,
                                   h=cfg.h_est_m, rho=cfg.rho_est_kgm3, fa=cfg.fa_est)


def truth(cfg):
    """True initial state of the design plant: the study's overrides, else the well's."""
    return derive.design_truth(well_spec(cfg), cfg.system, h=cfg.h_true_m, rho=cfg.rho_true_kgm3, fa=cfg.fa_true)


def start_level(cfg):
    """The riser level the plant starts at, m above the pump: ``h_true_m`` or the well's mud level."""
    return well_spec(cfg).level(cfg.system) if cfg.h_true_m is None else cfg.h_true_m


def base_friction_model(cfg):
    """The friction model of chapter 4 the study names (``friction``), without a model-error state."""
    bp = None if cfg.pwl_breakpoints_lpm is None else units.lpm_to_m3s(np.asarray(cfg.pwl_breakpoints_lpm, float))
    return make_friction(cfg.friction, bp)


def friction_model(cfg):
    """The estimator's friction model: the study's, with the BHP model-error state when its tuning has one."""
    from mpdlib.studies import tuning
    base = base_friction_model(cfg)
    return WithBias(base) if tuning.has_bias(tuning.resolve(cfg)) else base


def sensors(cfg):
    """Sensor configuration in SI (p_out every grid step)."""
    return SensorConfig(
        sigma_pout=units.bar_to_pa(cfg.sigma_pout_bar), sigma_bhp=units.bar_to_pa(cfg.sigma_bhp_bar),
        pout_interval_s=cfg.dt_s, bhp_interval_s=cfg.bhp_interval_s, bhp_delay_s=cfg.bhp_delay_s,
        bhp_min_flow=units.lpm_to_m3s(cfg.bhp_min_flow_lpm),
        pout_outages=tuple(map(tuple, cfg.pout_outages_s)), bhp_outages=tuple(map(tuple, cfg.bhp_outages_s)))


def uses_guard(cfg, batch=False):
    """Whether the study's filter runs behind the live-data guard (:mod:`mpdlib.estimation.guard`).

    ``guard = "auto"``: in a single run, not in a batch. The batched EKF is the
    Monte-Carlo engine, whose chapter measures the filter's consistency (the NIS
    and NEES distributions a gate would truncate) and whose runs must equal
    single runs of the same filter (``tests/test_batched.py``); gating per run
    would need per-run histories of refusals and inflations inside its
    rollback, so a batch refuses ``guard = "on"``.
    """
    if cfg.guard == "on" and batch:
        raise ValueError("guard = 'on': a batch of runs (run_batch, the batched EKF) runs without the live-data "
                         "guard; allowed: guard = 'auto' or 'off' in a batch, or run_study for one guarded run")
    return cfg.guard == "on" or (cfg.guard == "auto" and not batch)


def guard(cfg, model, well_params):
    """The live-data guard of a single run (:class:`~mpdlib.estimation.guard.Guard`), None if the study has none."""
    if not uses_guard(cfg):
        return None
    from mpdlib.estimation.guard import Guard
    sc = sensors(cfg)
    fr = model.friction
    bias = 2 + fr.bias_index if isinstance(fr, WithBias) else None
    return Guard(sc.sigma_pout, sc.sigma_bhp, cfg.dt_s, well_params.q_max, horizon_steps(cfg.bhp_delay_s, cfg.dt_s),
                 mode=cfg.fusion, bias_index=bias, gate_nis=cfg.gate_nis,
                 run_n={"pout": cfg.gate_run_pout, "bhp": cfg.gate_run_bhp},
                 stuck_window=int(round(cfg.stuck_window_s / cfg.dt_s)))


def fusion(cfg, model, well_params, filt, batch=False):
    """The late-sample fusion driving ``filt``, behind the study's live-data guard (single runs)."""
    g = guard(cfg, model, well_params) if uses_guard(cfg, batch) else None
    return DelayedFusion(filt, horizon_steps(cfg.bhp_delay_s, cfg.dt_s), cfg.fusion, guard=g)


def telemetry(cfg, rng):
    """The study's sensors, with its injected faults (:mod:`mpdlib.sensors.faults`) when it has any."""
    tel = Telemetry(sensors(cfg), cfg.dt_s, rng)
    if not cfg.faults:
        return tel
    from mpdlib.sensors.faults import FaultySensors, check_faults
    return FaultySensors(tel, check_faults("faults", cfg.faults, cfg.t_end_s), horizon_steps(cfg.bhp_delay_s, cfg.dt_s))


def friction_fit(cfg):
    """The friction fits of the study's high-fidelity well (for the thesis's well, the ``friction`` chapter's)."""
    from mpdlib.analysis.frictionfit import DEFAULT_BREAKPOINTS_LPM, fit_family
    bp = DEFAULT_BREAKPOINTS_LPM if cfg.pwl_breakpoints_lpm is None else cfg.pwl_breakpoints_lpm
    return fit_family(cfg.system, breakpoints_lpm=bp, well=well_spec(cfg))


def design_model(cfg, well_params):
    """The estimator's design model: eqs 3.2-3.7, or :class:`~mpdlib.model.compressible.CompressibleModel`.

    The compressible model's bulk modulus and thermal expansion default to the
    high-fidelity mud's (known from the mud's lab data), or to 2 GPa and no
    temperature effect against the design plant. Its string volume and annulus
    inertia follow the well's geometry; its bit-flow lag ``tau`` is known (from
    the steady hydraulics) only for the thesis's well and mud, so any other well
    needs ``model_tau_s``.
    """
    cls = resolve(DESIGN_MODELS, "design_model", cfg.design_model)
    fr = friction_model(cfg)
    if cfg.design_model == "incompressible":
        return cls(cfg.system, well_params, fr)
    from mpdlib.model.compressible import DEFAULT_BETA
    spec = well_spec(cfg)
    beta, alpha = DEFAULT_BETA, 0.0
    if cfg.plant == "wellsim":
        mud = spec.mud(cfg.system)
        beta, alpha = mud.beta, mud.alpha
    beta = beta if cfg.model_beta_pa is None else cfg.model_beta_pa
    alpha = alpha if cfg.model_alpha_per_k is None else cfg.model_alpha_per_k
    geo = spec.geometry()
    if cfg.model_tau_s is None and not derive.is_thesis_hydraulics(spec, cfg.system):
        raise ValueError(f"model_tau_s = None: the compressible model's bit-flow lag is known only for the thesis's "
                         f"well and mud, not for well {spec.name!r}; give model_tau_s in s (> 0)")
    t = spec.temperature()
    return cls(cfg.system, well_params, fr, beta=beta, tau=cfg.model_tau_s, alpha=alpha,
               t_surface=t.t_surface, t_seabed=t.t_seabed, gradient=t.gradient,
               annulus_inertia=sum((z2 - z1) / area for z1, z2, area, _ in geo.annulus_sections()))


def _filter(cfg, model, est, theta0, fric_bar, q0):
    """One filter from the initial estimate ``est``; friction std and noise in bar at Q_REF (0: fixed friction).

    ``theta0`` holds the base friction's parameters; with a model-error state
    (:func:`mpdlib.studies.tuning.has_bias`) the filter appends ``b = 0`` with
    its initial std ``bias_std_bar`` and the tuning's random walk, and, for
    ``flow_bias``, lets the bias's noise follow the flow
    (:class:`~mpdlib.estimation.processnoise.FlowNoise`).
    """
    from mpdlib.studies import tuning
    fr = model.friction
    est.check_against(model.well)
    fixed = cfg.fric_std_rel == 0.0
    noise = tuning.noise(cfg)
    nb = 1 if noise is not None else 0
    sc_f = fr.scale[:fr.n - nb]
    x0 = np.r_[est.h, est.rho_a, theta0, np.zeros(nb)]
    P0_std = np.r_[cfg.h_std_m, cfg.rho_std_kgm3, cfg.fric_std_rel * fric_bar * sc_f]
    q_std = np.r_[cfg.q_h_m, cfg.q_rho_kgm3, (0.0 if fixed else cfg.q_fric_bar) * sc_f]
    if noise is not None:
        P0_std = np.r_[P0_std, units.bar_to_pa(cfg.bias_std_bar)]
        q_std = np.r_[q_std, units.bar_to_pa(noise.rw_bar)]
    if cfg.design_model == "compressible":  # rho_a is the pit density, plus the bit-flow state
        from mpdlib.model.compressible import Q_BIT_NOISE, Q_BIT_STD
        x0 = model.x0(est.h, model.reference_density(est.h, est.rho_a), np.r_[theta0, np.zeros(nb)], q0)
        P0_std, q_std = model.extend(P0_std, Q_BIT_STD), model.extend(q_std, Q_BIT_NOISE)
    sc = sensors(cfg)
    cls = resolve(ESTIMATORS, "estimator_kind", cfg.estimator_kind)
    filt = cls(model, x0, P0_std, q_std, sc.sigma_pout, sc.sigma_bhp, dt=cfg.dt_s, scaled=cfg.scaled)
    if noise is not None and (noise.sigma_bar > 0.0 or noise.rw_low_bar > 0.0 or noise.kappa_bar > 0.0):
        i = 2 + fr.bias_index
        sb = filt.scale[i]
        filt.set_flow_noise(FlowNoise(filt.Q, i, kappa=units.bar_to_pa(noise.kappa_bar) / np.sqrt(Q_REF) / sb,
                                      low=(units.bar_to_pa(noise.rw_low_bar) / sb) ** 2 * cfg.dt_s,
                                      q_split=units.lpm_to_m3s(LOW_FLOW_LPM), sigma=units.bar_to_pa(noise.sigma_bar) / sb,
                                      q_corr=None if noise.qcorr_lpm is None else
                                      units.lpm_to_m3s(noise.qcorr_lpm)), q0)
    return filt


def estimator(cfg, model, q0, p_out0=None):
    """The filter of this study, started at main-pump flow ``q0`` (m^3/s).

    ``estimator_kind = "ekf"`` / ``"ukf"``: one augmented filter (chapter 5,
    appendix A). ``"switched"``: a :class:`~mpdlib.estimation.switched.SwitchedEKF`
    of linear-friction filters, one per band between ``switch_edges_lpm``.
    ``friction_init = "table"`` starts the friction from the well's initial F_a
    (tables 6.2/6.3 for the thesis's well); ``"fit"`` from the fit of this
    friction model to the high-fidelity well's friction curve. ``p_out0``, the
    plant's p_out at the start (Pa), is needed when the well's file gives no
    initial level (:func:`initial_estimate`).
    """
    est = initial_estimate(cfg, p_out0)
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
            filters.append(_filter(cfg, model, est, np.array([fa]), fric_bar, q0))
        return SwitchedEKF(filters, edges, q0)
    if cfg.friction_init == "fit":
        theta0 = np.asarray(friction_fit(cfg)["fits"][cfg.friction]["theta"])
    else:
        theta0 = getattr(model.friction, "base", model.friction).from_linear(est.F_a)
    return _filter(cfg, model, est, theta0, fric_bar, q0)


def plant(cfg, well_params, rng):
    """The plant: the design model with the well's truth, or the high-fidelity well itself.

    The high-fidelity well takes the well's geometry, mud, temperature and pumps
    (its pump limit overridden by ``q_max_lpm`` when given) and starts at the
    study's level; ``rng`` (a generator, or one per run) drives the design
    plant's flow disturbance.
    """
    cls = resolve(PLANTS, "plant", cfg.plant)
    if cfg.plant == "wellsim":
        spec = well_spec(cfg)
        return cls(cfg.system, **spec.wellsim_kwargs(cfg.system, cfg.q_max_lpm), n_cells=cfg.wellsim_cells,
                   h0=start_level(cfg))
    return cls(cfg.system, well_params, truth(cfg), rng, sigma_q=units.lpm_to_m3s(cfg.plant_sigma_q_lpm),
               sigma_rho=cfg.plant_sigma_rho_kgm3)


def profile(cfg, well_params):
    """The study's flow profile, scaled to the well's pump limit (the thesis's profiles are for 2000 l/min)."""
    spec = well_spec(cfg)
    return make_profile(cfg.flow_profile, cfg.system, well_params.q_max,
                        cfg.flow_scale * spec.pump_q_max_lpm / THESIS_PUMP_LIMIT_LPM)


def build_study(cfg, cache=None, seeds=None):
    """All components of a study: one run (``seeds=None``, seed ``cfg.seed``) or a batch of design-plant runs.

    ``cache`` records the high-fidelity well once per configuration and replays
    it (:mod:`mpdlib.plant.cache`). A batch needs ``plant = "design"``,
    ``estimator_kind = "ekf"`` and ``design_model = "incompressible"``.
    """
    from mpdlib.model.simplified import SimplifiedModel
    spec = well_spec(cfg)
    w = well(cfg)
    prof = profile(cfg, w)
    model = design_model(cfg, w)
    simple = SimplifiedModel(cfg.system, w, base_friction_model(cfg))   # for the plant's friction "truth"
    if seeds is None:
        rng_plant, rng_sensors = spawn(cfg.seed, 2)
    else:
        rng_plant, rng_sensors = spawn_runs(seeds, 2)
    if cache is not None and cfg.plant == "wellsim":
        from mpdlib.plant.cache import cached
        key = (spec.key(), cfg.system, cfg.wellsim_cells, start_level(cfg), cfg.flow_profile, cfg.flow_scale,
               cfg.q_max_lpm, cfg.t_end_s, cfg.dt_s)
        pl = cached(cache, key, lambda: plant(cfg, w, rng_plant))
    else:
        pl = plant(cfg, w, rng_plant)
    p_out0 = None
    if cfg.h_est_m is None and spec.level(cfg.system, "estimate") is None:   # the level from the first p_out
        p_out0 = float(np.ravel(pl.reset(*prof.at(0.0))["p_out"])[0])
    filt = estimator(cfg, model, prof.at(0.0)[0], p_out0)
    if seeds is not None:
        from mpdlib.estimation.batched import BatchedEKF
        filt = BatchedEKF.from_ekf(filt, len(rng_plant))
    tel = telemetry(cfg, rng_sensors)
    fus = fusion(cfg, model, w, filt, batch=seeds is not None)
    n_steps = int(round(cfg.t_end_s / cfg.dt_s)) + 1
    return Study(w, model, simple, prof, pl, tel, filt, fus, Schedule(prof, cfg.dt_s), n_steps)
