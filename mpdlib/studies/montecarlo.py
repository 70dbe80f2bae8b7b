"""Design-plant Monte Carlo: many seeds of one estimation study at once.

:func:`run_batch` runs ``R`` seeds of a :class:`~mpdlib.studies.estimation.StudyConfig`
against the design plant through the same loop as
:func:`~mpdlib.studies.estimation.run_study`
(:func:`mpdlib.studies.loop.simulate`), with batched components: the plant's
level and density, the sensors and the filter
(:class:`~mpdlib.estimation.batched.BatchedEKF`) carry a runs axis. Its noise
streams are exactly those of :func:`~mpdlib.studies.estimation.run_study`:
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

from dataclasses import dataclass

import numpy as np

from mpdlib.analysis.metrics import normalised_innovations
from mpdlib.model.friction import Q_REF
from mpdlib.studies.build import build_study, truth
from mpdlib.studies.columns import estimation_table, step_std
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.loop import Recorder, simulate
from mpdlib.validate import check_int

__all__ = ["BatchResult", "run_batch"]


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


class _Consistency:
    """Per step of a batch: NEES over the estimated states and over (h, rho_a), and the filter's BHP and friction std."""

    def __init__(self, model, theta_true, active, N, R):
        self.model, self.theta_true, self.active = model, theta_true, active
        self.hr = np.array([i for i in (0, 1) if i in active])
        self.nees, self.nees_hr = np.empty((N, R)), np.empty((N, R))
        self.bhp_std, self.fqref_std = np.empty((N, R)), np.empty((N, R))

    def __call__(self, k, out, filt):
        xt = np.column_stack([out["h"], out["rho_a"], np.broadcast_to(self.theta_true, (out["h"].size,
                                                                                           self.theta_true.size))])
        e = (filt.x_phys - xt) / filt.scale          # in the filter's scaled coordinates
        Ps = filt.P
        for store, sel in ((self.nees, self.active), (self.nees_hr, self.hr)):
            es = e[:, sel]
            store[k] = np.einsum("ri,ri->r", es, np.linalg.solve(Ps[:, sel][:, :, sel], es[:, :, None])[:, :, 0])
        self.bhp_std[k], self.fqref_std[k] = step_std(self.model, filt.x_phys, filt.P_phys, out["q_in"])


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

    Returns
    -------
    BatchResult
    """
    if cfg is None:
        cfg = StudyConfig.from_params(**params)
    else:
        base = cfg.asdict() if isinstance(cfg, StudyConfig) else dict(cfg)
        cfg = StudyConfig.from_params(**{**base, **params})
    for name, allowed in (("plant", "design"), ("estimator_kind", "ekf"), ("design_model", "incompressible")):
        if getattr(cfg, name) != allowed:
            raise ValueError(f"{name} = {getattr(cfg, name)!r}: run_batch runs the design plant with the augmented "
                             f"EKF on the simplified model; allowed value {allowed!r} (use run_study otherwise)")
    seeds = np.array([cfg.seed] if seeds is None else [check_int("seed", s, lo=0) for s in seeds], dtype=np.int64)
    if seeds.size == 0:
        raise ValueError("seeds is empty; give at least one seed")
    R = seeds.size
    st = build_study(cfg, seeds=seeds.tolist())
    model, filt, N = st.model, st.filter, st.n_steps
    fr = model.friction
    theta_true = _exact_linear(fr, truth(cfg).F_a)
    theta_true = np.full(fr.n, np.nan) if theta_true is None else theta_true
    active = np.flatnonzero((np.diag(filt.P[0]) > 0) | (np.diag(filt.Q) > 0))
    cons = _Consistency(model, theta_true, active, N, R)
    rec = Recorder(store_P=store_P, on_step=cons)
    steps = N
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=N, desc=f"run_batch ({R} runs)", unit="step")
        inner = rec.on_step
        rec.on_step = lambda k, out, f: (inner(k, out, f), bar.update(1))
    simulate(st.plant, st.sensors, st.fusion, st.controller, steps, cfg.dt_s, rec)
    if progress:
        bar.close()
    tab = estimation_table(rec, model, st.simple, cfg.dt_s, stds=(cons.bhp_std, cons.fqref_std))
    columns = {c: (v if v.ndim == 1 else v.T) for c, v in tab.items()}
    X, P = rec.states()
    innov, innov_S = rec.innovations()                            # (N, R, 2), (N, R, 2, 2)
    nis, nis_dim = normalised_innovations(innov, innov_S)
    x_true = np.concatenate([np.stack([rec.series("h"), rec.series("rho_a")], axis=-1),
                             np.broadcast_to(theta_true, (N, R, fr.n))], axis=-1)
    u = np.column_stack([rec.series(k) for k in ("q_in", "q_out", "q_fill")])
    return BatchResult(
        seeds=seeds, t_s=tab["t_s"], u=u, state_names=("h", "rho_a") + tuple(fr.names),
        x=np.moveaxis(X, 0, 1), P_diag=np.moveaxis(np.array(rec.P_diag), 0, 1),
        P=None if P is None else np.moveaxis(P, 0, 1), x_true=np.moveaxis(x_true, 0, 1),
        nees=cons.nees.T, nees_dim=int(active.size), nees_hr=cons.nees_hr.T,
        innov=np.moveaxis(innov, 0, 1), innov_S=np.moveaxis(innov_S, 0, 1), nis=nis.T, nis_dim=nis_dim.T,
        columns=columns, n_rollbacks=np.zeros(R, dtype=int) + st.fusion.rollbacks,
        n_bhp_arrivals=np.isfinite(columns["bhp_meas_bar"]).sum(axis=1), params=cfg.asdict())
