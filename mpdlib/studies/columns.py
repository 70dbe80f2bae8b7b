"""The results table of an estimation run, built once from a :class:`~mpdlib.studies.loop.Recorder`.

One definition serves a single run (columns ``(N,)``) and a batch (columns
``(N, R)``). The columns, in this order, are the stable layout readers' scripts
depend on (edge units, the unit in the name):

``t_s q_in_lpm q_out_lpm q_fill_lpm`` (the flows the pumps delivered), ``h_true_m
h_est_m h_std_m rho_true_kgm3 rho_est_kgm3 rho_std_kgm3 fric_true_bar fric_est_bar
fqref_true_bar fqref_est_bar fqref_std_bar pout_true_bar pout_est_bar pout_meas_bar
bhp_true_bar bhp_est_bar bhp_std_bar bhp_meas_bar bhp_meas_stamp_s``, then one
``theta_<name>_est`` per friction parameter, and, when the run has them,
``q_bit_est_lpm`` (compressible design model), ``active_filter`` and
``fa_band<i>_est`` (switched bank), and, for a run behind the live-data guard
(:mod:`mpdlib.estimation.guard`), its flags per step: ``pout_rejected
pout_reason bhp_rejected bhp_reason packets_dropped flow_flagged flow_reason
pout_stuck nis_alarm cov_inflated`` (counts or 0/1, reason codes of
:data:`mpdlib.estimation.validation.REASONS`; a BHP decision is at the step the
sample arrived) and ``q_in_used_lpm``, the main-pump flow the filter was given.
``pout_meas_bar`` and ``bhp_meas_bar`` are the samples as they arrived, faults
included.

The "true" friction is that of eq. 3.4/3.7: the plant's BHP minus the
hydrostatic BHP of the simplified model with the plant's ``rho_a_hyd`` (the
density that makes the static BHP exact; for the design plant its own
``rho_a``). The true friction at 1000 l/min is the plant's ``fqref`` (NaN for
the high-fidelity well, which has no such parameter).
"""

import numpy as np

from mpdlib import units
from mpdlib.model.friction import Q_REF

COLUMNS = ("t_s q_in_lpm q_out_lpm q_fill_lpm h_true_m h_est_m h_std_m rho_true_kgm3 rho_est_kgm3 "
           "rho_std_kgm3 fric_true_bar fric_est_bar fqref_true_bar fqref_est_bar fqref_std_bar "
           "pout_true_bar pout_est_bar pout_meas_bar bhp_true_bar bhp_est_bar bhp_std_bar "
           "bhp_meas_bar bhp_meas_stamp_s").split()
"""The fixed leading columns of every estimation table."""


def quadratic_form(v, P):
    """``sqrt(v^T P v)`` over the last axes: ``v (..., n)``, ``P (..., n, n)``."""
    return np.sqrt(np.einsum("...i,...ij,...j->...", v, P, v))


def step_std(model, x, P, q_in):
    """Standard deviations of the BHP estimate and of the friction at 1000 l/min from one step's ``(x, P)``, Pa."""
    nf = model.friction.n
    g_ref = model.friction.grad(Q_REF)
    return (quadratic_form(model.H_bhp(x, q_in), P),
            quadratic_form(g_ref, P[..., 2:2 + nf, 2:2 + nf]))


def estimation_table(rec, model, simple, dt, stds=None):
    """The table of a run from its recorder (see the module docstring for the columns).

    Parameters
    ----------
    rec : mpdlib.studies.loop.Recorder
    model : design model
        The estimator's (incompressible or compressible).
    simple : mpdlib.model.simplified.SimplifiedModel
        Eqs 3.3-3.4 with the study's well, for the friction "truth".
    dt : float
        Grid step, s.
    stds : tuple of arrays, optional
        ``(bhp_std, fqref_std)`` in Pa per step when the recorder kept no full
        covariance (they were computed on the fly with :func:`step_std`).
    """
    X, P = rec.states()
    N = X.shape[0]
    q = {k: rec.series(k) for k in ("q_in", "q_out", "q_fill")}
    batch = X.ndim == 3
    qx = q["q_in"][:, None] if batch and q["q_in"].ndim == 1 else q["q_in"]
    fr, nf = model.friction, model.friction.n
    th = X[..., 2:2 + nf]
    if stds is None:
        stds = step_std(model, X, P, qx)
    pd = np.array(rec.P_diag)
    h, rho_hyd, bhp = rec.series("h"), rec.series("rho_a_hyd"), rec.series("bhp")
    hyd = simple.hydrostatic_bhp(np.stack([h, rho_hyd], axis=-1))
    tab = {
        "t_s": np.arange(N) * dt,
        "q_in_lpm": units.m3s_to_lpm(q["q_in"]), "q_out_lpm": units.m3s_to_lpm(q["q_out"]),
        "q_fill_lpm": units.m3s_to_lpm(q["q_fill"]),
        "h_true_m": h, "h_est_m": X[..., 0], "h_std_m": np.sqrt(pd[..., 0]),
        "rho_true_kgm3": rec.series("rho_a"), "rho_est_kgm3": model.mean_density(X),
        "rho_std_kgm3": np.sqrt(pd[..., 1]),
        "fric_true_bar": units.pa_to_bar(bhp - hyd),
        "fric_est_bar": units.pa_to_bar(fr.value(model.friction_flow(X, qx), th)),
        "fqref_true_bar": units.pa_to_bar(rec.series("fqref")),
        "fqref_est_bar": units.pa_to_bar(fr.value(Q_REF, th)),
        "fqref_std_bar": units.pa_to_bar(stds[1]),
        "pout_true_bar": units.pa_to_bar(rec.series("p_out")), "pout_est_bar": units.pa_to_bar(model.p_out(X)),
        "pout_meas_bar": units.pa_to_bar(_samples(rec.z_pout, X.shape[:-1])),
        "bhp_true_bar": units.pa_to_bar(bhp), "bhp_est_bar": units.pa_to_bar(model.bhp(X, qx)),
        "bhp_std_bar": units.pa_to_bar(stds[0]),
    }
    z_bhp = _samples([None if a is None else a[1] for a in rec.arrival], X.shape[:-1])
    stamp = np.array([np.nan if a is None else a[0] * dt for a in rec.arrival])
    tab["bhp_meas_bar"] = units.pa_to_bar(z_bhp)
    tab["bhp_meas_stamp_s"] = np.where(np.isfinite(z_bhp), stamp[:, None], np.nan) if batch else stamp
    for i, name in enumerate(fr.names):
        tab[f"theta_{name}_est"] = th[..., i]
    for name, i in model.extra_states().items():
        tab[f"{name}_est_lpm"] = units.m3s_to_lpm(X[..., i])
    if rec.flags:
        from mpdlib.estimation.guard import FLAG_KEYS
        for key in FLAG_KEYS:
            v = np.array([f[key] for f in rec.flags], dtype=float)
            tab["q_in_used_lpm" if key == "q_in_used" else key] = units.m3s_to_lpm(v) if key == "q_in_used" else v
    trace = rec.trace[0] if rec.trace else {}
    for key in trace:
        tab[key] = np.array([tr[key] for tr in rec.trace], dtype=float)
    return tab


def _samples(values, shape):
    """Per-step samples (``None`` where none) as an array of ``shape``, NaN where absent."""
    out = np.full(shape, np.nan)
    for k, v in enumerate(values):
        if v is not None:
            out[k] = v
    return out
