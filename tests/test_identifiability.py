"""Fisher information and Cramér–Rao bounds (mpdlib.analysis.identifiability).

* linear-Gaussian: the covariance recursion equals filterpy's KalmanFilter, and
  the real-time (delayed) bound equals a filter that fuses only what arrived;
* the design model: our AugmentedEKF started at the truth on noise-free data has
  exactly the bound's covariance (continuous, delayed and gated BHP), and on the
  runner's noisy nominal study it is within a few 1e-4 of it;
* hand-worked regressions; the bound falls with more data; finite-difference
  check of the sensitivities.
"""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from mpdlib.analysis import identifiability as idf
from mpdlib import units
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.model.friction import Linear, Q_REF
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import RECONSTRUCTED_TRUTH, WellParams
from mpdlib.studies import build
from mpdlib.studies.profiles import make_profile
from mpdlib.studies.estimation import StudyConfig, run_study

from conftest import FRICTIONS, assert_jacobian, central_fd, friction_by_name, rel_err_cov


def random_system(rng, N=80, n=3, m=2, miss=0.3):
    A = rng.normal(size=(n, n))
    P0 = A @ A.T + n * np.eye(n)
    B = rng.normal(size=(n, n)) * 0.1
    Q = B @ B.T + 1e-3 * np.eye(n)
    F = np.eye(n) + 0.05 * rng.normal(size=(n, n))
    H = rng.normal(size=(N, m, n))
    sig = rng.uniform(0.2, 2.0, m)
    w = np.where(rng.random((N, m)) < miss, 0.0, 1.0 / sig ** 2)
    return P0, Q, F, H, w


def filterpy_covariances(P0, Q, F, H, w, keep=None):
    """filterpy KalmanFilter covariances after each step; ``keep(k, j)`` says which samples to fuse."""
    N, m, n = H.shape
    kf = KalmanFilter(dim_x=n, dim_z=1)
    kf.P, kf.Q, kf.F = P0.copy(), Q.copy(), F.copy()
    out = []
    for k in range(N):
        if k:
            kf.predict()
        rows = [j for j in range(m) if w[k, j] > 0 and (keep is None or keep(k, j))]
        if rows:
            kf.dim_z = len(rows)
            kf.update(np.zeros((len(rows), 1)), R=np.diag(1.0 / w[k, rows]), H=H[k, rows, :])
        out.append(kf.P.copy())
    return np.array(out)


# ----------------------------------------------------------------- linear-Gaussian toy cases
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_kalman_covariance_equals_filterpy(seed):
    rng = np.random.default_rng(seed)
    P0, Q, F, H, w = random_system(rng)
    ours = idf.kalman_covariance(P0, Q, H, w, F)
    ref = filterpy_covariances(P0, Q, F, H, w)
    assert max(rel_err_cov(a, b) for a, b in zip(ours, ref)) < 1e-10


@pytest.mark.parametrize("delays", [(0, 7), (3, 11), (5, 5)])
def test_realtime_covariance_equals_filter_on_arrived_samples(delays):
    rng = np.random.default_rng(7)
    P0, Q, F, H, w = random_system(rng, N=50)
    rt = idf.realtime_covariance(P0, Q, H, w, np.array(delays), F)
    for t in (0, 3, 6, 10, 11, 12, 25, 49):
        ref = filterpy_covariances(P0, Q, F, H[:t + 1], w[:t + 1], keep=lambda k, j: k + delays[j] <= t)[-1]
        assert rel_err_cov(rt[t], ref) < 1e-10, t


def test_fisher_information_equals_kalman_without_process_noise():
    rng = np.random.default_rng(11)
    P0, _, _, H, w = random_system(rng, N=60)
    delays = np.array([0, 9])
    C = idf.crlb(idf.fisher_information(H, w, np.linalg.inv(P0), delays))
    K = idf.realtime_covariance(P0, np.zeros_like(P0), H, w, delays)
    assert max(rel_err_cov(a, b) for a, b in zip(C, K)) < 1e-10


def test_crlb_of_singular_information_is_nan():
    H = np.array([[[1.0, 1.0]], [[2.0, 2.0]]])        # two samples of the same combination
    C = idf.crlb(idf.fisher_information(H, np.ones((2, 1))))
    assert np.all(np.isnan(C))


def test_two_parameter_regression_hand_worked():
    """y_k = a + b t_k + v_k: var(b) = 12 s^2 / (N (N^2 - 1)), var(a) = 2 s^2 (2N - 1) / (N (N + 1))."""
    N, s = 40, 0.3
    t = np.arange(N, dtype=float)
    H = np.stack([np.ones(N), t], axis=1)[:, None, :]
    C = idf.crlb(idf.fisher_information(H, np.full((N, 1), 1 / s ** 2)))[-1]
    assert C[1, 1] == pytest.approx(12 * s ** 2 / (N * (N ** 2 - 1)), rel=1e-12)
    assert C[0, 0] == pytest.approx(2 * s ** 2 * (2 * N - 1) / (N * (N + 1)), rel=1e-12)
    assert C[0, 1] == pytest.approx(-6 * s ** 2 / (N * (N + 1)), rel=1e-12)


def test_design_model_two_parameter_case_hand_worked():
    """Level held and known, BHP only, flat prior on (rho_a, F_a), q_in a square wave between q1 and q2.

    Then BHP_k = c + rho_a g L + F_a q_k with L = d + h - h_r constant: a straight-line fit
    in q with intercept rho_a g L, so var(F_a) = s^2 / Sxx, Sxx = sum (q_k - qbar)^2, and
    var(rho_a) = s^2 (1/N + qbar^2 / Sxx) / (g L)^2. With n1 samples at q1 and n2 at q2,
    Sxx = n1 n2 dq^2 / N, so sigma(F_a q) = s q sqrt(N / (n1 n2)) / dq.
    """
    well = WellParams()
    ident = idf.IdentModel(SimplifiedModel("agr", well, Linear()))
    prof = idf.excitation_profile("square", 200.0, 200.0, 1999.0, level="hold")
    s = 0.2e5
    exp = idf.Experiment(ident, [2130.0, 1840.0, 4e7], prof, [idf.Channel("bhp", s)], 1999.0,
                         P0_std=[0.0, np.inf, np.inf])
    b = exp.run()
    q = b.traj.u[:, 0]
    N = q.size
    Sxx = np.sum((q - q.mean()) ** 2)
    L = well.d + 2130.0 - well.h_r
    assert b.P[-1, 2, 2] == pytest.approx(s ** 2 / Sxx, rel=1e-10)
    assert b.P[-1, 1, 1] == pytest.approx(s ** 2 * (1 / N + q.mean() ** 2 / Sxx) / (well.g * L) ** 2, rel=1e-9)
    assert np.all(b.P[:, 0, :] == 0)                                   # h known
    n1, n2 = np.sum(q > q.mean()), np.sum(q < q.mean())
    assert n1 + n2 == N
    dq = units.lpm_to_m3s(400.0)
    assert b.friction_std(Q_REF)[-1] == pytest.approx(s * Q_REF * np.sqrt(N / (n1 * n2)) / dq, rel=1e-10)
    assert np.all(np.isnan(b.P[0, 1:, 1:]))                            # one sample: not identifiable


# ----------------------------------------------------------------- the design model
def noise_free_ekf_run(cfg, n_steps):
    """Drive the runner's EKF, started at the truth, with exact measurements; P_phys after each step."""
    well = build.well(cfg)
    prof = make_profile(cfg.flow_profile, cfg.system, well.q_max)
    model = SimplifiedModel(cfg.system, well, build.friction_model(cfg))
    ekf = build.estimator(cfg, model, prof.at(0.0)[0])
    tr = build.truth(cfg)
    x = np.array([tr.h, tr.rho_a, tr.F_a])
    sc = build.sensors(cfg)
    every, delay = int(sc.bhp_interval_s), int(sc.bhp_delay_s)
    fus = DelayedFusion(ekf, delay + 1)
    queue, out = {}, []
    for k in range(n_steps):
        u = prof.at(max(k - 1.0, 0.0))
        if k:
            x[0] += (u[0] + u[2] - u[1]) / well.A
        if k % every == 0 and u[0] >= sc.bhp_min_flow:
            queue.setdefault(k + delay, []).append((k, model.bhp(x, u[0])))
        fus.step(u, model.p_out(x), queue.pop(k, []))
        out.append(ekf.P_phys.copy())
    return np.array(out)


@pytest.mark.parametrize("kw", [{}, {"bhp_interval_s": 30.0, "bhp_delay_s": 30.0},
                                {"bhp_interval_s": 10.0, "bhp_delay_s": 20.0, "bhp_min_flow_lpm": 400.0}])
def test_ekf_at_truth_has_the_bound_covariance(kw):
    tr = RECONSTRUCTED_TRUTH["agr"]
    params = dict(t_end_s=1600.0, h_est_m=tr.h, rho_est_kgm3=tr.rho_a, fa_est=tr.F_a, **kw)
    b = idf.friction_bound(process_noise="ekf", **params)
    P = noise_free_ekf_run(StudyConfig.from_params(**params), b.t.size)
    err = max(rel_err_cov(a, c) for a, c in zip(P, b.P))
    assert err < 1e-8, err


def test_bound_is_close_to_the_runners_noisy_ekf():
    """Noisy data and a wrong start: the EKF's H is evaluated at its estimate, not at the truth.

    Until the first change of q_in (700-800 s) has been seen the friction direction is nearly
    unobservable and the EKF's few-per-cent state errors change its covariance by a
    few per cent; once q_in has moved, the two agree to better than 3e-3.
    """
    for kw in ({}, {"bhp_interval_s": 30.0, "bhp_delay_s": 30.0}):
        res = run_study(t_end_s=2000.0, **kw)
        b = idf.friction_bound(process_noise="ekf", t_end_s=2000.0, **kw)
        tab = res.table
        k = tab["t_s"] >= 900.0
        for col, std in (("fqref_std_bar", units.pa_to_bar(b.friction_std())), ("h_std_m", b.std("h")),
                         ("rho_std_kgm3", b.std("rho_a"))):
            rel = np.max(np.abs(tab[col][k] / std[k] - 1))
            assert rel < 3e-3, (kw, col, rel)


def test_bound_is_below_the_plant_free_ekf_bound_and_zero_noise_path_agrees():
    """Process noise only adds uncertainty; with q = 0 both code paths give the same answer."""
    e_plant = idf.from_study(process_noise="plant", t_end_s=1200.0)
    e_ekf = idf.from_study(process_noise="ekf", t_end_s=1200.0)
    e_none = idf.from_study(process_noise="none", t_end_s=1200.0)
    b_plant, b_ekf, b_none = idf.evaluate([e_plant, e_ekf, e_none])
    assert np.all(b_none.friction_std() <= b_plant.friction_std() * (1 + 1e-9))
    assert np.all(b_plant.friction_std() <= b_ekf.friction_std() * (1 + 1e-9))
    traj, H, w, delays = e_none.arrays()
    S = e_none.ident.scale
    K = idf.kalman_covariance(np.diag((e_none.P0_std / S) ** 2), np.zeros((3, 3)), H * S, w) * np.outer(S, S)
    # information form (inverse of a nearly singular correlation early on) against covariance form
    assert max(rel_err_cov(a, c) for a, c in zip(K, b_none.P)) < 1e-7


@pytest.mark.parametrize("friction", FRICTIONS)
def test_rows_are_the_models_jacobians(friction, rng):
    fr = friction_by_name(friction)
    for system in ("agr", "ors"):
        m = SimplifiedModel(system, WellParams(), fr)
        ident = idf.IdentModel(m)
        h, rho = rng.uniform(1900, 2140, 5), rng.uniform(1700, 1900, 5)
        q = rng.uniform(0, 0.03, 5)
        X = np.column_stack([h, rho, np.ones((5, fr.n))])
        for kind, ref in (("pout", lambda x, qq: m.H_pout(x)), ("bhp", m.H_bhp)):
            R = ident.rows(kind, X, q)
            for i in range(5):
                np.testing.assert_allclose(R[i], ref(X[i], q[i]), rtol=1e-14, atol=0)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_sensitivities_by_finite_differences(system):
    """dy_k/dx_0 along a whole run, all three channels, against central differences of the simulated outputs."""
    well = WellParams()
    fr = friction_by_name("full_quadratic")
    ident = idf.IdentModel(SimplifiedModel(system, well, fr), Linear())
    prof = make_profile("nominal", system, well.q_max)
    x0 = np.r_[RECONSTRUCTED_TRUTH[system].h, RECONSTRUCTED_TRUTH[system].rho_a, fr.from_linear(4e7), 4e8]
    x0[2:2 + fr.n] += fr.scale
    kinds = ("pout", "bhp", "sp")
    steps = np.arange(0, 3001, 97)

    def outputs(x):
        tr = idf.trajectory(ident, x, prof, 3000.0)
        return np.array([ident.measure(kd, tr.x[k], tr.u[k, 0]) for k in steps for kd in kinds])

    tr = idf.trajectory(ident, x0, prof, 3000.0)
    J = idf.sensitivities(ident, tr, kinds)[steps].reshape(-1, ident.n)
    J_fd, tol = central_fd(outputs, x0, ident.scale * 1e-3 + np.r_[0.1, 0.1, np.zeros(ident.n - 2)])
    assert_jacobian(J, J_fd, tol, rtol=1e-7)


def test_standpipe_model_is_bhp_plus_string_friction_minus_string_column():
    well = WellParams()
    ident = idf.IdentModel(SimplifiedModel("agr", well, Linear()), Linear())
    x, q = np.array([2130.0, 1840.0, 4e7, 4e8]), 0.0167
    p_sp = ident.measure("sp", x, q)
    assert p_sp == pytest.approx(ident.measure("bhp", x, q) - 1840.0 * well.g * well.d + 4e8 * q, rel=1e-14)
    # with the string full of the same mud: p_sp = p_out - rho_a g h_r + (F_a + F_s) q
    assert p_sp == pytest.approx(ident.measure("pout", x, q) - 1840.0 * well.g * well.h_r + 4.4e8 * q, rel=1e-12)


# ----------------------------------------------------------------- more data, smaller bound
def test_bound_never_grows_without_process_noise():
    for kw in ({}, {"bhp_interval_s": 30.0, "bhp_delay_s": 60.0, "bhp_min_flow_lpm": 400.0}):
        b = idf.friction_bound(process_noise="none", **kw)
        d = np.einsum("kii->ki", b.P)
        assert np.all(np.diff(d, axis=0) <= 1e-12 * d[:-1])


def loewner_ge(A, B, tol=1e-9):
    """A >= B in the positive-semidefinite order (relative to the size of A)."""
    S = np.sqrt(np.diag(A))
    return np.linalg.eigvalsh((A - B) / np.outer(S, S)).min() >= -tol


def test_more_samples_or_channels_give_a_smaller_bound():
    base = dict(process_noise="plant", t_end_s=1800.0)
    b1, b30, b30d = idf.evaluate([idf.from_study(**base), idf.from_study(bhp_interval_s=30.0, **base),
                                  idf.from_study(bhp_interval_s=30.0, bhp_delay_s=60.0, **base)])
    assert loewner_ge(b30.P[-1], b1.P[-1])
    assert loewner_ge(b30d.P[-1], b30.P[-1])            # real time: late samples have not arrived yet
    on_time = idf.from_study(bhp_interval_s=30.0, bhp_delay_s=60.0, **base).run(realtime=False)
    assert rel_err_cov(on_time.P[-1], b30.P[-1]) < 1e-12  # after the run the delay does not matter
    sp = idf.from_study(sigma_sp_bar=0.5, string_fa=4e8, **base).run()
    assert loewner_ge(b1.P[-1], sp.P[-1][:3, :3])


def test_friction_increment_of_an_affine_model():
    """F = Fa1 q + Fa2: the constant trades with rho_a at every flow, the slope does not."""
    b = idf.friction_bound(process_noise="plant", friction="affine", t_end_s=1800.0)
    lin = idf.friction_bound(process_noise="plant", t_end_s=1800.0)
    C = b.P[-1, 2:4, 2:4]
    assert b.friction_std(Q_REF, 0.0)[-1] == pytest.approx(Q_REF * np.sqrt(C[0, 0]), rel=1e-12)
    assert b.friction_std(Q_REF)[-1] > 50 * lin.friction_std(Q_REF)[-1]
    assert b.friction_std(Q_REF, 0.0)[-1] < 2 * lin.friction_std(Q_REF)[-1]


@pytest.mark.parametrize("noise", ["plant", "none"])
def test_bound_at_chosen_times_is_the_full_bound_there(noise):
    kw = dict(process_noise=noise, bhp_interval_s=30.0, bhp_delay_s=120.0, t_end_s=1500.0)
    full = idf.friction_bound(**kw)
    times = [0.0, 60.0, 900.0, 1500.0]
    part = idf.friction_bound(times=times, **kw)
    assert part.t.tolist() == times and part.steps.tolist() == [0, 60, 900, 1500]
    assert np.array_equal(part.P, full.P[part.steps]) or max(
        rel_err_cov(a, b) for a, b in zip(part.P, full.P[part.steps])) < 1e-12
    with pytest.raises(ValueError, match="grid times"):
        idf.friction_bound(times=[0.5], **kw)


def test_time_to_and_index():
    b = idf.friction_bound(process_noise="plant", t_end_s=1800.0)
    t10 = b.time_to(0.10)
    k = b.index(t10)
    assert np.all(b.friction_rel()[k:] <= 0.10) and b.friction_rel()[k - 1] > 0.10
    assert np.isnan(idf.friction_bound(process_noise="plant", flow_profile="level_steps",
                                       t_end_s=1800.0).time_to(0.10))


# ----------------------------------------------------------------- profiles and validation
@pytest.mark.parametrize("kind", idf.EXCITATIONS)
def test_excitation_profile(kind):
    p = idf.excitation_profile(kind, 300.0, 120.0, 600.0, level="hold")
    q = idf.profile_flows(p, np.arange(0.0, 601.0))
    assert np.allclose(q[:, 0], q[:, 1]) and np.all(q[:, 2] == 0)
    assert units.m3s_to_lpm(q[:, 0]).max() == pytest.approx(1300.0, abs=1e-6)
    assert units.m3s_to_lpm(q[:, 0]).min() == pytest.approx(700.0, abs=1e-6)
    free = idf.excitation_profile(kind, 300.0, 120.0, 600.0, level="free")
    assert np.allclose(idf.profile_flows(free, np.arange(0.0, 601.0))[:, 1], units.lpm_to_m3s(1000.0))
    flat = idf.excitation_profile(kind, 0.0, 120.0, 600.0)
    assert np.allclose(idf.profile_flows(flat, np.arange(0.0, 601.0))[:, 0], units.lpm_to_m3s(1000.0))


def test_refusals():
    ident = idf.IdentModel(SimplifiedModel("agr", WellParams(), Linear()))
    prof = make_profile("nominal", "agr", WellParams().q_max)
    with pytest.raises(ValueError, match="channel kind"):
        idf.Channel("spp", 1e4)
    with pytest.raises(ValueError, match="string_friction"):
        idf.Experiment(ident, [2130.0, 1840.0, 4e7], prof, [idf.Channel("sp", 1e4)], 100.0)
    with pytest.raises(ValueError, match="flat prior"):
        idf.Experiment(ident, [2130.0, 1840.0, 4e7], prof, [idf.Channel("bhp", 1e4)], 100.0,
                       P0_std=[1.0, np.inf, 1.0], q_std=[1e-4, 0, 0])
    with pytest.raises(ValueError, match="whole multiple"):
        idf.Experiment(ident, [2130.0, 1840.0, 4e7], prof, [idf.Channel("bhp", 1e4, 1.5)], 100.0,
                       P0_std=[1.0, 1.0, 1e7]).run()
    with pytest.raises(ValueError, match="leaves the riser"):
        idf.trajectory(ident, [2149.0, 1840.0, 4e7], idf.excitation_profile("square", 500.0, 1000.0, 1000.0,
                                                                         level="free"), 1000.0)
    with pytest.raises(ValueError, match="string_fa"):
        idf.from_study(sigma_sp_bar=0.5)
    with pytest.raises(ValueError, match="plant"):
        idf.from_study(plant="wellsim")
    with pytest.raises(ValueError, match="process_noise"):
        idf.from_study(process_noise="bogus")


# ----------------------------------------------------------------- the chapter's base study, the sweep runner
def test_setup_params_experiment_and_wave():
    S = idf.Setup(t_end_s=600.0, sigma_bhp_bar=0.4)
    assert S.params(bhp_interval_s=30.0) == dict(system="agr", t_end_s=600.0, q_max_lpm=2000.0, sigma_pout_bar=0.05,
                                                 sigma_bhp_bar=0.4, well="thesis", well_overrides={},
                                                 guard="off", bhp_interval_s=30.0)
    e = S.experiment(**idf.TELEMETRY["delayed"])
    assert e.q_std[0] > 0 and e.q_std[2] == 0                          # "plant" noise: level only
    assert [c.sigma for c in e.channels] == [units.bar_to_pa(0.05), units.bar_to_pa(0.4)]
    assert e.channels[1].interval_s == 30.0 and e.channels[1].delay_s == 30.0
    q = idf.profile_flows(S.wave(100.0, 120.0, "square"), np.arange(0.0, 601.0))
    assert units.m3s_to_lpm(q[:, 0]).max() == pytest.approx(1100.0) and np.allclose(q[:, 0], q[:, 1])
    m = S.design_model("ors")
    assert m.system == "ors" and m.well.q_max == pytest.approx(units.lpm_to_m3s(2000.0))
    for bad in (dict(system="xyz"), dict(t_end_s=0.0), dict(q_mean_lpm=3000.0), dict(target_rel=-0.1)):
        with pytest.raises(ValueError):
            idf.Setup(**bad)


def test_bound_through_the_sweep_runner_equals_the_direct_one(tmp_path):
    """The bound as a study of mpdlib.studies.sweep (local executor, one table row per point) is the direct one."""
    from mpdlib.studies.sweep import read_rows, register_study, run_sweep

    base = dict(system="agr", t_end_s=1800.0)

    def crlb_point(seed=None, **kw):  # the bound is deterministic; the seed only labels the run
        b = idf.from_study(process_noise="plant", **kw).run(times=[kw["t_end_s"]])
        return {"rel": float(b.friction_rel()[-1]), "sigma_bar": float(units.pa_to_bar(b.friction_std()[-1]))}

    register_study("crlb-test", crlb_point)
    grid = {("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)], "sigma_bhp_bar": [0.1, 0.2, 0.4]}
    rep = run_sweep("crlb-test", tmp_path / "crlb.jsonl", base=base, grid=grid, seeds=[1], executor="local")
    rows = [r for r in read_rows(tmp_path / "crlb.jsonl", latest=True) if r["status"] == "ok"]
    assert rep.n_ok == 6 and len(rows) == 6
    seen = set()
    for r in rows:
        p = r["params"]
        direct = idf.friction_bound(process_noise="plant", times=[1800.0], **base, **{
            k: p[k] for k in ("bhp_interval_s", "bhp_delay_s", "sigma_bhp_bar")})
        assert r["metrics"]["rel"] == direct.friction_rel()[-1]
        assert r["metrics"]["sigma_bar"] == units.pa_to_bar(direct.friction_std()[-1])
        seen.add((p["bhp_interval_s"], p["sigma_bhp_bar"]))
    assert seen == {(iv, s) for iv in (1.0, 30.0) for s in (0.1, 0.2, 0.4)}
