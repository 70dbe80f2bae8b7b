"""Design-plant Monte Carlo: many seeds of one estimation study at once.

:func:`run_batch` runs ``R`` seeds of a :class:`~mpdlib.studies.estimation.StudyConfig`
against the design plant, vectorised: the plant's level and density, the
sensors and the filter (:class:`~mpdlib.estimation.batched.BatchedEKF`). Its
noise streams are exactly those of :func:`~mpdlib.studies.estimation.run_study`:
for seed ``s``, ``np.random.SeedSequence(s).spawn(2)`` gives the plant's
generator (child 0: per step ``k >= 1`` one flow-disturbance draw if
``plant_sigma_q_lpm > 0``, then one density draw if ``plant_sigma_rho_kgm3 > 0``)
and the telemetry's (child 1: per step ``k`` one p_out draw when p_out is
sampled, then one BHP draw when BHP is sampled, drawn whether or not the sample
is lost to gating or an outage). Each seed's whole stream is drawn up front (a
block of ``standard_normal`` values equals the same number of single draws), so
run ``r`` of ``run_batch(cfg, seeds)`` equals ``run_study(seed=seeds[r])`` to
rounding.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from mpdlib import units
from mpdlib.estimation.batched import BatchedEKF
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.model.friction import Q_REF, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.plant.design import WellLevelError
from mpdlib.sensors.telemetry import Telemetry
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.profiles import make_profile
from mpdlib.validate import check_int

__all__ = ["BatchResult", "run_batch"]


_COLUMNS = ("t_s q_in_lpm q_out_lpm q_fill_lpm h_true_m h_est_m h_std_m rho_true_kgm3 rho_est_kgm3 "
            "rho_std_kgm3 fric_true_bar fric_est_bar fqref_true_bar fqref_est_bar fqref_std_bar "
            "pout_true_bar pout_est_bar pout_meas_bar bhp_true_bar bhp_est_bar bhp_std_bar "
            "bhp_meas_bar bhp_meas_stamp_s").split()


@dataclass
class BatchResult:
    """The runs of :func:`run_batch`: per-run tables and the ingredients of NEES and NIS.

    Shapes use ``R`` runs, ``N`` grid steps and ``n`` states. Arrays are in
    physical units (SI) unless named otherwise; ``R``-first arrays may be views.

    Attributes
    ----------
    seeds : ndarray (R,)
    t_s : ndarray (N,)
        Grid times, s.
    u : ndarray (N, 3)
        Flows ``(q_in, q_out, q_fill)`` held into each step, m^3/s (shared by the runs).
    state_names : tuple of str
        ``("h", "rho_a", <friction parameter names>)``.
    x : ndarray (R, N, n)
        The filter's real-time estimate after fusing what arrived at each step.
    P_diag : ndarray (R, N, n)
        Its variances.
    P : ndarray (R, N, n, n) or None
        Its full covariance (``store_P=True``).
    x_true : ndarray (R, N, n)
        The truth in the filter's state: the design plant's level and density, and
        the friction parameters that reproduce its linear friction ``F_a q``
        (``friction.from_linear(F_a)``), NaN when the friction model cannot
        reproduce it exactly (``quadratic``).
    nees : ndarray (R, N)
        ``e^T P^-1 e`` with ``e = x - x_true``, over the states that are
        estimated (those with a non-zero initial or process variance);
        ``nees_dim`` states. NaN where the truth is NaN.
    nees_hr : ndarray (R, N)
        The same over (h, rho_a) alone (2 degrees of freedom).
    innov : ndarray (R, N, 2)
        Innovation of the update at each step's stamp, over (p_out, BHP), Pa;
        NaN where that measurement was absent. With late BHP and rollback it is
        the innovation of the last re-run of that step, which is the one a filter
        that received every sample on time would have had.
    innov_S : ndarray (R, N, 2, 2)
        Its covariance ``H P^- H^T + R``, Pa^2; NaN rows/columns where absent.
    nis : ndarray (R, N)
        ``y^T S^-1 y`` over the measurements present; ``nis_dim`` (R, N) of them (NaN if none).
    columns : dict
        Run-study columns (edge units): ``(R, N)`` arrays, or ``(N,)`` ones shared by the runs.
    n_rollbacks, n_bhp_arrivals : ndarray (R,)
    params : dict
        The study's parameters (``StudyConfig``); ``seed`` there is not used (see ``seeds``).
    """

    seeds: np.ndarray
    t_s: np.ndarray
    u: np.ndarray
    state_names: tuple
    x: np.ndarray
    P_diag: np.ndarray
    P: object
    x_true: np.ndarray
    nees: np.ndarray
    nees_dim: int
    nees_hr: np.ndarray
    innov: np.ndarray
    innov_S: np.ndarray
    nis: np.ndarray
    nis_dim: np.ndarray
    columns: dict
    n_rollbacks: np.ndarray
    n_bhp_arrivals: np.ndarray
    params: dict

    @property
    def n_runs(self):
        return self.seeds.size

    @property
    def err(self):
        """State error ``x - x_true``, shape (R, N, n)."""
        return self.x - self.x_true

    @property
    def bhp_err_bar(self):
        """BHP estimate error, bar, shape (R, N)."""
        return self.columns["bhp_est_bar"] - self.columns["bhp_true_bar"]

    def table(self, r):
        """Run ``r``'s table: the columns of :func:`~mpdlib.studies.estimation.run_study` (plus ``bhp_err_bar``)."""
        tab = {}
        for c, v in self.columns.items():
            tab[c] = np.array(v[r] if v.ndim == 2 else v)
        tab["bhp_err_bar"] = tab["bhp_est_bar"] - tab["bhp_true_bar"]
        return tab

    def metrics(self, r):
        """Run ``r``'s metrics, as :func:`~mpdlib.studies.estimation.run_study`'s (``estimation_metrics`` and counts)."""
        from mpdlib.analysis.metrics import estimation_metrics
        p = self.params
        windows = [("pout", *w) for w in p["pout_outages_s"]] + [("bhp", *w) for w in p["bhp_outages_s"]]
        m = estimation_metrics(self.table(r), windows=windows)
        m["n_rollbacks"] = int(self.n_rollbacks[r])
        m["n_bhp_arrivals"] = int(self.n_bhp_arrivals[r])
        return m


def _exact_linear(friction, F_a):
    """``friction.from_linear(F_a)`` if it reproduces ``F_a q`` at every flow, else None."""
    theta = np.asarray(friction.from_linear(F_a), dtype=float)
    q = np.array([0.0, 0.3, 1.0, 1.7, 3.0]) * Q_REF
    F = friction.value(q, theta)
    return theta if np.allclose(F, F_a * q, rtol=1e-12, atol=1e-9 * abs(F_a) * Q_REF) else None


def _nis(y, S):
    """``y^T S^-1 y`` over the finite entries of ``y`` (N, 2, R) / ``S`` (N, 2, 2, R), and their number."""
    m = np.isfinite(y)
    dim = m.sum(axis=1)
    yz = np.where(m, y, 0.0)
    mm = m[:, :, None] & m[:, None, :]
    eye = np.eye(2)[None, :, :, None]
    Sz = np.where(mm, S, eye)
    a, b, c, d = Sz[:, 0, 0], Sz[:, 0, 1], Sz[:, 1, 0], Sz[:, 1, 1]
    det = a * d - b * c
    y0, y1 = yz[:, 0], yz[:, 1]
    nis = (y0 * (d * y0 - b * y1) + y1 * (a * y1 - c * y0)) / det
    return np.where(dim > 0, nis, np.nan), dim


def run_batch(cfg=None, seeds=None, progress=False, store_P=True, **params):
    """Run one design-plant study for many seeds at once (vectorised plant, sensors and filter).

    Parameters
    ----------
    cfg : mpdlib.studies.estimation.StudyConfig or dict, optional
        The study; keyword ``params`` build or override it (as :func:`~mpdlib.studies.estimation.run_study`'s).
        It must use ``plant="design"``, ``estimator_kind="ekf"`` and
        ``design_model="incompressible"``.
    seeds : sequence of int, optional
        One run per seed (default: ``[cfg.seed]``). Run ``r`` uses seed
        ``seeds[r]``'s noise streams exactly as ``run_study(seed=seeds[r])`` does
        (see the module docstring), so it equals that run to rounding.
    progress : bool
        Show a tqdm progress bar over the grid steps.
    store_P : bool
        Keep the full covariance of every step (``R N n^2`` floats: 216 MB for
        1000 runs of 3000 steps with 3 states); the variances are always kept.
        The rest of the result holds about ``(3 n + 22) R N`` floats (740 MB
        for 1000 runs of 3000 steps, 150 MB for 200).

    Returns
    -------
    BatchResult
    """

    if cfg is None:
        cfg = StudyConfig.from_params(**params)
    else:
        base = asdict(cfg) if isinstance(cfg, StudyConfig) else dict(cfg)
        cfg = StudyConfig.from_params(**{**base, **params})
    for name, allowed in (("plant", "design"), ("estimator_kind", "ekf"), ("design_model", "incompressible")):
        if getattr(cfg, name) != allowed:
            raise ValueError(f"{name} = {getattr(cfg, name)!r}: run_batch runs the design plant with the augmented "
                             f"EKF on the simplified model; allowed value {allowed!r} (use run_study otherwise)")
    seeds = np.array([cfg.seed] if seeds is None else [check_int("seed", s, lo=0) for s in seeds], dtype=np.int64)
    if seeds.size == 0:
        raise ValueError("seeds is empty; give at least one seed")
    R, dt = seeds.size, cfg.dt_s
    well = cfg.well()
    profile = make_profile(cfg.flow_profile, cfg.system, well.q_max, cfg.flow_scale)
    model = cfg.design(well)
    fr = model.friction
    nf, n = fr.n, model.n
    ekf = BatchedEKF.from_ekf(cfg.estimator(model, profile.at(0.0)[0]), R)
    sc = cfg.sensors()
    tel = Telemetry(sc, dt, None)
    horizon = int(math.ceil(cfg.bhp_delay_s / dt)) + 1

    N = int(round(cfg.t_end_s / dt)) + 1
    t = np.arange(N) * dt
    U = np.array([profile.at(max(tk - dt, 0.0)) for tk in t])  # zero-order hold, as run_study

    # --- each seed's noise streams, exactly as run_study draws them (module docstring)
    truth = cfg.truth().check_against(well)
    sigma_q, sigma_rho = units.lpm_to_m3s(cfg.plant_sigma_q_lpm), cfg.plant_sigma_rho_kgm3
    n_pl = int(sigma_q > 0) + int(sigma_rho > 0)
    pout_at = np.arange(N) % tel.pout_every == 0
    bhp_at = np.arange(N) % tel.bhp_every == 0
    per_step = pout_at.astype(int) + bhp_at
    start = np.concatenate([[0], np.cumsum(per_step)[:-1]])
    i_pout, i_bhp = start, start + pout_at  # position of each step's draws in the telemetry stream
    plant_draws = np.zeros((N, 2, R))       # [flow, density] disturbance draws per step (0 if not drawn)
    tel_pout = np.zeros((N, R))
    tel_bhp = np.zeros((N, R))
    for r, s in enumerate(seeds):
        ch = np.random.SeedSequence(int(s)).spawn(2)
        if n_pl:
            d = np.random.default_rng(ch[0]).standard_normal((N - 1) * n_pl).reshape(N - 1, n_pl)
            j = 0
            if sigma_q > 0:
                plant_draws[1:, 0, r] = d[:, j]
                j += 1
            if sigma_rho > 0:
                plant_draws[1:, 1, r] = d[:, j]
        draws = np.random.default_rng(ch[1]).standard_normal(int(per_step.sum()))
        tel_pout[pout_at, r] = draws[i_pout[pout_at]]
        tel_bhp[bhp_at, r] = draws[i_bhp[bhp_at]]

    def lost(tk, windows):
        return any(t0 <= tk < t1 for t0, t1 in windows)

    # --- the truth in the filter's state, and which states NEES covers
    theta_true = _exact_linear(fr, truth.F_a)
    theta_true = np.full(nf, np.nan) if theta_true is None else theta_true
    active = np.flatnonzero((np.diag(ekf._P[:, :, 0]) > 0) | (np.diag(ekf.Q) > 0))
    hr = np.array([i for i in (0, 1) if i in active])
    g_ref = fr.grad(Q_REF)

    # --- storage, runs last during the loop
    X = np.empty((N, n, R))
    XT = np.empty((N, n, R))
    XT[:, 2:] = theta_true[None, :, None]
    PD = np.empty((N, n, R))
    PF = np.empty((N, n, n, R)) if store_P else None
    INN = np.full((N, 2, R), np.nan)
    INS = np.full((N, 2, 2, R), np.nan)
    NEES = np.empty((N, R))
    NEES_HR = np.empty((N, R))
    col = {c: np.full((N, R), np.nan) for c in ("pout_true_bar", "bhp_true_bar", "bhp_std_bar", "fqref_std_bar",
                                                 "pout_meas_bar", "bhp_meas_bar", "bhp_meas_stamp_s")}

    def record(step, filt):
        y, S = filt.innovation()
        INN[step], INS[step] = y.T, S.transpose(1, 2, 0)

    fusion = DelayedFusion(ekf, horizon, cfg.fusion, on_update=record)
    h = np.full(R, truth.h)
    rho = np.full(R, truth.rho_a)
    F_a = truth.F_a
    pm, w = SimplifiedModel(cfg.system, well, Linear()), well
    pending = {}
    SS = np.outer(ekf.scale, ekf.scale)[:, :, None]
    steps = range(N)
    if progress:
        from tqdm import tqdm
        steps = tqdm(steps, desc=f"run_batch ({R} runs)", unit="step")
    for k in steps:
        uk = U[k]
        q_in = uk[0]
        if k > 0:  # the design plant (DesignPlant.step), all runs at once
            dq = sigma_q * plant_draws[k, 0] if sigma_q > 0 else 0.0
            h = h + dt * ((uk[0] + uk[2] - uk[1]) / w.A + dq / w.A)
            if sigma_rho > 0:
                rho = rho + sigma_rho * np.sqrt(dt) * plant_draws[k, 1]
            bad = ~((0.0 < h) & (h < w.h_r))
            if bad.any():
                r = int(np.flatnonzero(bad)[0])
                raise WellLevelError(f"mud level h = {h[r]:.2f} m at t = {t[k]:g} s left the riser (seed "
                                     f"{seeds[r]}); allowed range (0, {w.h_r:g}) m above the extraction pump")
        xt = np.stack([h, rho, np.full(R, F_a)])
        p_out = pm.p_out(xt.T)
        bhp = pm.bhp(xt.T, q_in)
        # --- telemetry (Telemetry.sample)
        z_pout = None
        if pout_at[k] and not lost(t[k], sc.pout_outages):
            z_pout = p_out + sc.sigma_pout * tel_pout[k]
        if bhp_at[k] and q_in >= sc.bhp_min_flow and not lost(t[k], sc.bhp_outages):
            pending[k + tel.delay] = (k, bhp + sc.sigma_bhp * tel_bhp[k])
        arrivals = []
        if k in pending:
            stamp, z = pending.pop(k)
            arrivals.append((stamp, z))
        fusion.step(uk, z_pout, arrivals)
        # --- record
        xp = ekf._x * ekf.scale[:, None]
        Pp = ekf._P * SS
        X[k], XT[k, 0], XT[k, 1] = xp, h, rho
        PD[k] = np.einsum("iir->ir", Pp)
        if store_P:
            PF[k] = Pp
        Hb = model.H_bhp(xp.T, q_in).T
        col["bhp_std_bar"][k] = np.sqrt(np.einsum("ir,ijr,jr->r", Hb, Pp, Hb)) / units.PA_PER_BAR
        Pf = Pp[2:2 + nf, 2:2 + nf]
        col["fqref_std_bar"][k] = np.sqrt(np.einsum("i,ijr,j->r", g_ref, Pf, g_ref)) / units.PA_PER_BAR
        e = (xp - XT[k]) / ekf.scale[:, None]
        for out, sel in ((NEES, active), (NEES_HR, hr)):
            es = e[sel]
            Ps = ekf._P[np.ix_(sel, sel)].transpose(2, 0, 1)
            out[k] = np.einsum("ri,ri->r", es.T, np.linalg.solve(Ps, es.T[:, :, None])[:, :, 0])
        col["pout_true_bar"][k], col["bhp_true_bar"][k] = p_out / units.PA_PER_BAR, bhp / units.PA_PER_BAR
        if z_pout is not None:
            col["pout_meas_bar"][k] = z_pout / units.PA_PER_BAR
        if arrivals:
            col["bhp_meas_bar"][k] = arrivals[-1][1] / units.PA_PER_BAR
            col["bhp_meas_stamp_s"][k] = arrivals[-1][0] * dt

    # --- the remaining columns, vectorised over (N, R)
    q_in = U[:, 0]
    th = X[:, 2:]                                          # (N, nf, R)
    phi = fr.basis(q_in).T                                 # (nf, N)
    columns = {"t_s": t, "q_in_lpm": units.m3s_to_lpm(U[:, 0]), "q_out_lpm": units.m3s_to_lpm(U[:, 1]),
               "q_fill_lpm": units.m3s_to_lpm(U[:, 2])}
    hydro = model.hydrostatic_bhp(X.transpose(0, 2, 1))   # (N, R)
    fric_est = np.einsum("in,nir->nr", phi, th)
    est = {
        "h_true_m": XT[:, 0], "rho_true_kgm3": XT[:, 1],
        "h_est_m": X[:, 0], "h_std_m": np.sqrt(PD[:, 0]), "rho_est_kgm3": X[:, 1], "rho_std_kgm3": np.sqrt(PD[:, 1]),
        "fric_true_bar": np.broadcast_to((F_a * q_in / units.PA_PER_BAR)[:, None], (N, R)),
        "fric_est_bar": fric_est / units.PA_PER_BAR,
        "fqref_true_bar": np.broadcast_to(F_a * Q_REF / units.PA_PER_BAR, (N, R)),
        "fqref_est_bar": np.einsum("i,nir->nr", g_ref, th) / units.PA_PER_BAR,
        "pout_est_bar": model.p_out(X.transpose(0, 2, 1)) / units.PA_PER_BAR,
        "bhp_est_bar": (hydro + fric_est) / units.PA_PER_BAR,
    }
    for c in _COLUMNS:
        if c not in columns:
            columns[c] = (est[c] if c in est else col[c]).T
    for i, name in enumerate(fr.names):
        columns[f"theta_{name}_est"] = th[:, i].T
    nis, nis_dim = _nis(INN, INS)
    return BatchResult(
        seeds=seeds, t_s=t, u=U, state_names=("h", "rho_a") + tuple(fr.names),
        x=np.moveaxis(X, -1, 0), P_diag=np.moveaxis(PD, -1, 0), P=None if PF is None else np.moveaxis(PF, -1, 0),
        x_true=np.moveaxis(XT, -1, 0), nees=NEES.T, nees_dim=int(active.size), nees_hr=NEES_HR.T,
        innov=np.moveaxis(INN, -1, 0), innov_S=np.moveaxis(INS, -1, 0), nis=nis.T, nis_dim=nis_dim.T,
        columns=columns, n_rollbacks=np.zeros(R, dtype=int) + fusion.rollbacks,
        n_bhp_arrivals=np.isfinite(col["bhp_meas_bar"]).sum(axis=0), params=asdict(cfg))
