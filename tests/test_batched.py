"""The batched EKF (mpdlib.estimation.batched) against the filterpy-based AugmentedEKF and DelayedFusion.

Agreement is measured as in ``tests/test_delayed.py``: a state's difference is
divided by its size plus its standard deviation, ``|dx_i| / (|x_i| + sigma_i)``
(friction parameters that start at 0 make a plain ``|dx_i| / |x_i|``
meaningless), and a covariance entry's by the standard deviations,
``|dP_ij| / sqrt(P_ii P_jj)`` (the plain relative error on the diagonal).

The two filters do the same arithmetic in a different order (einsum over the
runs against filterpy's BLAS products and LAPACK inverse, regrouped
measurement functions), so they differ by rounding amplified by the
conditioning of ``P`` (h and rho_a correlate to about -0.99999): 1e-13 to
3e-10 here for the linear and piecewise friction models. With the strongly
collinear ``q^2, q, 1`` basis of ``full_quadratic`` in the ORS system with late
BHP it comes close to 1e-9; there the filterpy filter differs from itself by
as much when one initial standard deviation changes by one ulp, and the test
checks the batched filter against that yardstick.
"""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.estimation.batched import BatchedEKF
from mpdlib.studies.montecarlo import run_batch
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.friction import Q_REF, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.studies.estimation import StudyConfig, run_study

from conftest import friction_by_name

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5
TOL = 1e-9
R_RUNS = 6


def filter_setup(system, friction):
    """Model, per-run initial estimates and the shared P0 std and process noise (as the runner builds them)."""
    fr = friction_by_name(friction)
    m = SimplifiedModel(system, WellParams(), fr)
    h0, rho0, fa0 = (2120.0, 1850.0, 3.41e7) if system == "agr" else (2020.0, 1880.0, 1.3e8)
    rng = np.random.default_rng(11)
    x0 = np.array([np.r_[h0 + rng.uniform(-10, 10), rho0 + rng.uniform(-20, 20),
                         fr.from_linear(fa0 * rng.uniform(0.8, 1.2))] for _ in range(R_RUNS)])
    fric_bar = units.pa_to_bar(fa0 * Q_REF)
    P0_std = np.r_[20.0, 30.0, 0.5 * fric_bar * fr.scale]
    q_std = np.r_[2e-4, 1e-3, 1e-3 * fr.scale]
    return m, x0, P0_std, q_std


def scenario(system, n, interval, seed):
    """Per-run flows and measurements on a 1 s grid: (u (n, R, 3), z_pout (n, R) NaN = missing, BHP samples).

    Flows step at random (each run its own), with zero-flow spells; p_out is
    missing at random and for every run in steps 100-109; BHP is sampled every
    ``interval`` steps and lost at random per run (gating).
    """
    rng = np.random.default_rng(seed)
    truth = SimplifiedModel(system, WellParams(), Linear())
    x = np.array([[2130.0, 1840.0, 4.0e7] if system == "agr" else [2040.0, 1865.0, 1.1e8]] * R_RUNS)
    x[:, 0] += rng.uniform(-5, 5, R_RUNS)
    q = np.tile([0.0167, 0.0167, 0.0], (R_RUNS, 1))
    us = np.empty((n, R_RUNS, 3))
    zp = np.full((n, R_RUNS), np.nan)
    bhp = np.full((n, R_RUNS), np.nan)
    for k in range(n):
        for r in range(R_RUNS):
            if rng.random() < 0.05:
                q_in = 0.0 if rng.random() < 0.15 else rng.uniform(0.003, 0.03)
                q_f = rng.uniform(0.0, 0.004) if system == "ors" else 0.0
                q[r] = (q_in, max(q_in + q_f + rng.uniform(-0.004, 0.004), 0.0), q_f)
            if k > 0:
                x[r, 0] += (q[r, 0] + q[r, 2] - q[r, 1]) / 0.652
            if rng.random() < 0.9 and not 100 <= k < 110:
                zp[k, r] = truth.p_out(x[r]) + rng.normal(0, SIG_POUT)
            if k % interval == 0 and rng.random() < 0.85:
                bhp[k, r] = truth.bhp(x[r], q[r, 0]) + rng.normal(0, SIG_BHP)
        us[k] = q
    return us, zp, bhp


def _seed(*names):
    return sum(i * ord(c) for i, c in enumerate("/".join(names), 1))


def worst(xb, Pb, xf, Pf):
    """(state, covariance) differences of one run, normalised as the module docstring says."""
    s = np.sqrt(np.diag(Pf))
    ex = np.max(np.abs(xb - xf) / (np.abs(xf) + s))
    eP = np.max(np.abs(Pb - Pf) / np.outer(s, s))
    assert np.isfinite(ex) and np.isfinite(eP), "non-finite state or covariance"
    return ex, eP


CASES = [(system, friction) for system in ("agr", "ors") for friction in ("linear", "piecewise")]


# ---------------------------------------------------------------- equivalence with the filterpy EKF
@pytest.mark.parametrize("system, friction", CASES + [("agr", "full_quadratic")])
def test_continuous_bhp_matches_filterpy_loop(system, friction):
    """Joint p_out + BHP updates with per-run inputs and masks: x, P, y and S at every step."""
    ex, eP, ey = _continuous_case(system, friction)
    assert ex < TOL and eP < TOL and ey < TOL


def _continuous_case(system, friction):
    m, x0, P0_std, q_std = filter_setup(system, friction)
    us, zp, zb = scenario(system, 300, 1, seed=_seed(system, friction))
    ekfs = [AugmentedEKF(m, x0[r], P0_std, q_std, SIG_POUT, SIG_BHP) for r in range(R_RUNS)]
    bekf = BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP)
    assert bekf.n_runs == R_RUNS
    ex = eP = ey = 0.0
    for k in range(len(us)):
        if k > 0:
            bekf.predict(us[k])
        bekf.update(z_pout=zp[k], z_bhp=zb[k], q_bhp=us[k, :, 0])
        yb, Sb = bekf.innovation()
        for r, e in enumerate(ekfs):
            if k > 0:
                e.predict(us[k, r])
            meas = [(kind, z[k, r], us[k, r, 0]) for kind, z in (("pout", zp), ("bhp", zb)) if np.isfinite(z[k, r])]
            e.update_many(meas)
            dx, dP = worst(bekf.x_phys[r], bekf.P_phys[r], e.x_phys, e.P_phys)
            ex, eP = max(ex, dx), max(eP, dP)
            present = np.isfinite([zp[k, r], zb[k, r]])
            assert np.array_equal(np.isfinite(yb[r]), present)
            if meas:   # filterpy keeps the innovation and S of its last update
                sf = np.sqrt(np.diag(e.S))
                ey = max(ey, np.max(np.abs(yb[r][present] - e.y[:, 0]) / sf),
                         np.max(np.abs(Sb[r][np.ix_(present, present)] - e.S) / np.outer(sf, sf)))
    print(f"{system}/{friction} continuous: max state diff {ex:.1e}, covariance {eP:.1e}, innovation {ey:.1e}")
    return ex, eP, ey


@pytest.mark.parametrize("system, friction", CASES)
def test_delayed_bhp_rollback_matches_delayed_fusion(system, friction):
    """BHP every 30 s, 30 s late, gated per run: BatchedDelayedFusion against DelayedFusion at every step."""
    ex, eP = _delayed_case(system, friction, "rollback", n=400)
    assert ex < TOL and eP < TOL


@pytest.mark.parametrize("mode", ["fresh", "drop"])
def test_delayed_bhp_naive_modes_match_delayed_fusion(mode):
    ex, eP = _delayed_case("ors", "linear", mode, n=200)
    assert ex < TOL and eP < TOL


def test_ill_conditioned_full_quadratic_agrees_to_rounding():
    """ORS, full quadratic friction, BHP 30 s / 30 s: the gap is no larger than filterpy's own rounding.

    The yardstick is the filterpy filter against itself with the initial level
    std changed by one ulp; the batched filter must stay within 4 times that
    (or within 1e-9).
    """
    ex, eP = _delayed_case("ors", "full_quadratic", "rollback", n=400)
    ux, uP = _delayed_case("ors", "full_quadratic", "rollback", n=400, ulp_reference=True)
    print(f"ors/full_quadratic delayed: batched - filterpy {max(ex, eP):.1e}, "
          f"filterpy(+1 ulp) - filterpy {max(ux, uP):.1e}")
    assert max(ex, eP) < max(TOL, 4 * max(ux, uP))
    assert max(ex, eP) < 1e-8


def _delayed_case(system, friction, mode, n, interval=30, delay=30, ulp_reference=False):
    """Max differences over all runs and steps; ``ulp_reference``: filterpy against filterpy(+1 ulp) instead."""
    m, x0, P0_std, q_std = filter_setup(system, friction)
    us, zp, zb = scenario(system, n, interval, seed=_seed(system, friction, mode))
    horizon = delay + 1   # the runner's
    fus = [DelayedFusion(AugmentedEKF(m, x0[r], P0_std, q_std, SIG_POUT, SIG_BHP), horizon, mode)
           for r in range(R_RUNS)]
    if ulp_reference:
        P0_ulp = P0_std.copy()
        P0_ulp[0] = np.nextafter(P0_ulp[0], np.inf)
        ref = [DelayedFusion(AugmentedEKF(m, x0[r], P0_ulp, q_std, SIG_POUT, SIG_BHP), horizon, mode)
               for r in range(R_RUNS)]
        ex = eP = 0.0
        for k in range(n):
            s = k - delay
            for f, g, r in zip(fus, ref, range(R_RUNS)):
                z = zp[k, r] if np.isfinite(zp[k, r]) else None
                arr = [(s, zb[s, r])] if s >= 0 and np.isfinite(zb[s, r]) else []
                f.step(tuple(us[k, r]), z, arr)
                g.step(tuple(us[k, r]), z, arr)
                dx, dP = worst(g.filter.x_phys, g.filter.P_phys, f.filter.x_phys, f.filter.P_phys)
                ex, eP = max(ex, dx), max(eP, dP)
        return ex, eP
    bfus = DelayedFusion(BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP), horizon, mode)
    ex = eP = 0.0
    for k in range(n):
        s = k - delay
        arrivals = [(s, zb[s])] if s >= 0 and np.isfinite(zb[s]).any() else []
        bfus.step(us[k], zp[k], arrivals)
        for r, f in enumerate(fus):
            z = zp[k, r] if np.isfinite(zp[k, r]) else None
            f.step(tuple(us[k, r]), z, [(s, zb[s, r])] if s >= 0 and np.isfinite(zb[s, r]) else [])
            dx, dP = worst(bfus.filter.x_phys[r], bfus.filter.P_phys[r], f.filter.x_phys, f.filter.P_phys)
            ex, eP = max(ex, dx), max(eP, dP)
    assert list(np.broadcast_to(bfus.rollbacks, (R_RUNS,))) == [f.rollbacks for f in fus]
    if mode == "rollback":
        assert np.min(bfus.rollbacks) >= (n - delay) // interval - 4
    print(f"{system}/{friction} delayed {interval}/{delay} s, {mode}: max state diff {ex:.1e}, covariance {eP:.1e}")
    return ex, eP


def test_a_rollback_leaves_runs_without_a_late_sample_bitwise_unchanged():
    """Re-running a run from its own stored prior with unchanged data gives the same bits.

    The rollback re-runs every run of a batch, so a run whose BHP samples were all
    gated off must come out exactly as in a batch that never rolls back.
    """
    m, x0, P0_std, q_std = filter_setup("ors", "full_quadratic")
    us, zp, zb = scenario("ors", 200, 30, seed=5)
    zb_gated = zb.copy()
    zb_gated[:, 0] = np.nan                           # run 0 never gets a BHP sample
    f = DelayedFusion(BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP), 31)
    g = DelayedFusion(BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP), 31)   # no BHP at all
    for k in range(200):
        s = k - 30
        arrivals = [(s, zb_gated[s])] if s >= 0 and np.isfinite(zb_gated[s]).any() else []
        f.step(us[k], zp[k], arrivals)
        g.step(us[k], zp[k])
        np.testing.assert_array_equal(f.filter.P[0], g.filter.P[0])
        np.testing.assert_array_equal(f.filter.x[0], g.filter.x[0])
    assert f.rollbacks[0] == 0 and 0 < f.rollbacks[1:].min() < 6 and g.rollbacks == 0


# ---------------------------------------------------------------- run_batch against run_study
def _same_tables(batch, r, study, tol=TOL):
    """Every run_study column equals the batch's, to ``tol`` of the column's largest magnitude."""
    tab = batch.table(r)
    for c, v in study.table.items():
        a = tab[c]
        assert np.array_equal(np.isnan(a), np.isnan(v)), f"column {c}: missing values differ"
        ref = np.nanmax(np.abs(v)) if np.isfinite(v).any() else 0.0
        np.testing.assert_allclose(a, v, rtol=tol, atol=tol * ref, equal_nan=True, err_msg=f"column {c}")
    m = batch.metrics(r)
    for key in ("n_rollbacks", "n_bhp_arrivals"):
        assert m[key] == study.metrics[key], key
    assert m["bhp_rmse_bar"] == pytest.approx(study.metrics["bhp_rmse_bar"], rel=1e-9)


@pytest.mark.parametrize("params", [
    dict(system="agr", t_end_s=600.0),
    dict(system="ors", t_end_s=1700.0, bhp_interval_s=30.0, bhp_delay_s=30.0, bhp_min_flow_lpm=400.0,
         plant_sigma_rho_kgm3=0.01),
], ids=["agr-continuous", "ors-delayed-gated"])
def test_one_run_equals_run_study(params):
    """run_batch with seeds [s] reproduces run_study(seed=s): the same noise streams, the same filter.

    A batch runs without the live-data guard (mpdlib.studies.build.uses_guard), so the single run it
    equals is the unguarded one (tests/test_faults.py: a fault-free guarded run equals it too).
    """
    batch = run_batch(seeds=[3], **params)
    _same_tables(batch, 0, run_study(seed=3, guard="off", **params))


def test_each_seed_of_a_batch_equals_its_run_study():
    params = dict(system="agr", t_end_s=500.0, bhp_interval_s=10.0, bhp_delay_s=25.0, friction="full_quadratic",
                  pout_outages_s=[[100.0, 150.0]], bhp_outages_s=[[200.0, 260.0]], plant_sigma_q_lpm=20.0)
    seeds = [1, 2, 5, 8, 13]
    batch = run_batch(StudyConfig.from_params(**params), seeds)
    for r, s in enumerate(seeds):
        _same_tables(batch, r, run_study(seed=s, guard="off", **params))
    assert len({float(batch.columns["h_true_m"][r, -1]) for r in range(len(seeds))}) == len(seeds)


def test_nees_and_nis_ingredients():
    res = run_batch(seeds=[4, 6, 9], system="ors", t_end_s=300.0, bhp_interval_s=30.0, bhp_delay_s=30.0)
    R, N, n = 3, 301, 3
    assert res.x.shape == res.x_true.shape == res.P_diag.shape == (R, N, n)
    assert res.P.shape == (R, N, n, n) and res.innov.shape == (R, N, 2) and res.innov_S.shape == (R, N, 2, 2)
    np.testing.assert_allclose(res.P_diag, np.diagonal(res.P, axis1=2, axis2=3))
    np.testing.assert_array_equal(res.err, res.x - res.x_true)
    np.testing.assert_allclose(res.x_true[:, :, 2], 1.1e8)   # linear friction: the plant's own F_a
    # NEES from the stored error and covariance (normalised by the standard deviations to keep it conditioned)
    d = np.sqrt(res.P_diag)
    e, C = res.err / d, res.P / (d[..., :, None] * d[..., None, :])
    nees = np.einsum("rni,rni->rn", e, np.linalg.solve(C, e[..., None])[..., 0])
    np.testing.assert_allclose(res.nees, nees, rtol=1e-6)
    assert res.nees_dim == 3
    # NIS from the innovations present
    for r, k in [(0, 0), (1, 30), (2, 31), (1, 299)]:
        y, S = res.innov[r, k], res.innov_S[r, k]
        p = np.isfinite(y)
        assert res.nis_dim[r, k] == p.sum()
        assert res.nis[r, k] == pytest.approx(y[p] @ np.linalg.solve(S[np.ix_(p, p)], y[p]), rel=1e-9)
    assert (res.nis_dim[:, 0:271:30] == 2).all()        # a rolled-back step: p_out with its late BHP
    assert (res.nis_dim[:, 300] == 1).all()              # its sample would arrive after the end
    assert (res.nis_dim[:, 31:60] == 1).all()            # between samples: p_out alone
    assert res.bhp_err_bar.shape == (R, N)


def test_progress_bar_and_no_full_covariance(capsys):
    res = run_batch(seeds=[1, 2], system="agr", t_end_s=20.0, progress=True, store_P=False)
    assert res.P is None and res.P_diag.shape == (2, 21, 3)
    assert "run_batch (2 runs)" in capsys.readouterr().err


# ---------------------------------------------------------------- pieces and refusals
def test_a_step_without_measurements_changes_nothing():
    m, x0, P0_std, q_std = filter_setup("agr", "linear")
    b = BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP)
    b.predict(np.tile([0.02, 0.018, 0.0], (R_RUNS, 1)))
    x, P, _ = b.snapshot()
    b.update(z_pout=np.full(R_RUNS, np.nan), z_bhp=None)
    np.testing.assert_array_equal(b.snapshot()[0], x)
    np.testing.assert_array_equal(b.snapshot()[1], P)
    assert np.isnan(b.innovation()[0]).all()


def test_refusals():
    m, x0, P0_std, q_std = filter_setup("agr", "linear")
    with pytest.raises(ValueError, match="number of runs"):
        BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP, n_runs=3)
    b = BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP)
    with pytest.raises(ValueError, match="no fill pump"):
        b.predict([0.02, 0.02, 0.001])
    with pytest.raises(ValueError, match="q_bhp"):
        b.update(z_bhp=np.full(R_RUNS, 1.6e8))
    f = DelayedFusion(b, 5)
    f.step([0.02, 0.02, 0.0])
    with pytest.raises(ValueError, match="future"):
        f.step([0.02, 0.02, 0.0], bhp=[(3, np.full(R_RUNS, 1.6e8))])
    for _ in range(8):
        f.step([0.02, 0.02, 0.0])
    with pytest.raises(ValueError, match="horizon_steps"):
        f.step([0.02, 0.02, 0.0], bhp=[(2, np.full(R_RUNS, 1.6e8))])
    with pytest.raises(ValueError, match="allowed value 'design'"):
        run_batch(seeds=[1], plant="wellsim")
    with pytest.raises(ValueError, match="allowed value 'incompressible'"):
        run_batch(seeds=[1], design_model="compressible")
