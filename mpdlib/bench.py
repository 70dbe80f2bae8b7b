"""Benchmarks printed by ``make bench`` (figures, never pass/fail).

Run with ``python -m mpdlib.bench``. Each figure is measured in this run.

The batched-filter figures compare :class:`~mpdlib.estimation.batched.BatchedEKF` on the
full batch (1000 runs x 3000 steps) with a loop of filterpy-based
:class:`~mpdlib.estimation.ekf.AugmentedEKF` filters. The loop would take minutes,
so it is timed on a subset of the runs (the first runs of the batch, all the
steps) and scaled per run; the printed line says so. Both see the same inputs
and measurements, and the line also gives the largest difference between the
two filters' final states on the runs that both ran. Times are the best of
several (3 batched runs, each of the 20 filterpy runs timed alone), the usual
way to keep a shared machine's other jobs out of a timing; the best of 20 short
runs favours the loop. The CPU-time ratio is printed beside the wall-clock one.
"""

import importlib.util
import time

import numpy as np


def ekf_step_cost(n_steps=3000, repeats=3):
    """Wall time per grid step of a full design-model study (plant + sensors + EKF + rollback)."""
    from mpdlib.studies.estimation import run_study
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_study(system="agr", t_end_s=float(n_steps), bhp_interval_s=30.0, bhp_delay_s=30.0)
        best = min(best, time.perf_counter() - t0)
    return best / n_steps, n_steps / best


def _synthetic_batch(n_runs, n_steps, interval, seed=0):
    """Per-run flows and measurements for the filter benchmarks (AGR, 1 s grid).

    The AGR nominal profile with a per-run flow offset and flow noise; p_out at
    every step (2 % lost at random), BHP every ``interval`` steps (5 % lost).
    Returns ``(model, x0, P0_std, q_std, u (N, R, 3), z_pout (N, R), z_bhp (N, R))``
    with NaN for a lost sample.
    """
    from mpdlib import units
    from mpdlib.model.friction import Linear, Q_REF
    from mpdlib.model.simplified import SimplifiedModel
    from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE, WellParams
    from mpdlib.studies.profiles import make_profile

    rng = np.random.default_rng(seed)
    well = WellParams()
    model = SimplifiedModel("agr", well, Linear())
    prof = make_profile("nominal", "agr", well.q_max)
    t = np.arange(n_steps, dtype=float)
    base = np.array([prof.at(max(tk - 1.0, 0.0)) for tk in t])               # (N, 3)
    u = np.repeat(base[:, None, :], n_runs, axis=1) * rng.uniform(0.9, 1.1, (1, n_runs, 1))
    u[..., 1] += units.lpm_to_m3s(rng.normal(0.0, 5.0, (n_steps, n_runs)))   # q_out noise
    u[..., 2] = 0.0
    u = np.maximum(u, 0.0)
    tr, est = RECONSTRUCTED_TRUTH["agr"], THESIS_INITIAL_ESTIMATE["agr"]
    dh = np.vstack([np.zeros((1, n_runs)), (u[1:, :, 0] - u[1:, :, 1]) / well.A])
    h = tr.h + np.cumsum(dh, axis=0)
    x = np.stack([h, np.full_like(h, tr.rho_a), np.full_like(h, tr.F_a)], axis=-1)   # (N, R, 3)
    p_out, bhp = model.p_out(x), model.bhp(x, u[..., 0])
    z_pout = p_out + rng.normal(0.0, 0.05e5, p_out.shape)
    z_pout[rng.random(p_out.shape) < 0.02] = np.nan
    z_bhp = np.full_like(bhp, np.nan)
    keep = (np.arange(n_steps) % interval == 0)[:, None] & (rng.random(bhp.shape) >= 0.05)
    z_bhp[keep] = (bhp + rng.normal(0.0, 0.2e5, bhp.shape))[keep]
    fric_bar = units.pa_to_bar(est.F_a * Q_REF)
    x0 = np.r_[est.h, est.rho_a, est.F_a]
    P0_std = np.r_[20.0, 30.0, 0.5 * fric_bar * model.friction.scale]
    q_std = np.r_[2e-4, 1e-3, 1e-3 * model.friction.scale]
    return model, x0, P0_std, q_std, u, z_pout, z_bhp


def batched_throughput(n_runs=1000, n_steps=3000, loop_runs=20, delayed=False, repeats=3, progress=True):
    """Wall times of the batched filter (all runs) and of a loop of filterpy filters (``loop_runs`` runs).

    ``delayed=False``: p_out and BHP every step, predict + joint update.
    ``delayed=True``: BHP every 30 s arriving 30 s late, fused by rollback
    (:class:`~mpdlib.estimation.fusion.DelayedFusion` driving the batched filter and each
    filterpy filter, horizon 31 steps as in the runner).

    Returns a dict: ``batched`` and ``per_run`` (s, the fastest of ``repeats``
    batched runs and of the ``loop_runs`` filterpy runs, wall clock),
    ``batched_cpu`` and ``per_run_cpu`` (the same in CPU time), ``loop`` (the
    loop's total wall time, s), ``loop_runs`` and ``max_diff`` (largest
    ``|dx| / (|x| + sigma)`` between the final states of the runs both did).
    """
    from mpdlib.estimation.batched import BatchedEKF
    from mpdlib.estimation.fusion import DelayedFusion
    from mpdlib.estimation.ekf import AugmentedEKF

    interval, delay = (30, 30) if delayed else (1, 0)
    model, x0, P0_std, q_std, u, zp, zb = _synthetic_batch(n_runs, n_steps, interval)
    sig = (0.05e5, 0.2e5)
    # --- the loop of filterpy filters, on the first loop_runs runs (inputs prepared outside the timing)
    loop_runs = min(loop_runs, n_runs)
    if delayed:
        work = [[(tuple(u[k, r]), None if np.isnan(zp[k, r]) else float(zp[k, r]),
                  [(k - delay, float(zb[k - delay, r]))] if k >= delay and np.isfinite(zb[k - delay, r]) else [])
                 for k in range(n_steps)] for r in range(loop_runs)]
    else:
        work = [[(tuple(u[k, r]), [(kind, float(z[k, r]), u[k, r, 0]) for kind, z in (("pout", zp), ("bhp", zb))
                                   if np.isfinite(z[k, r])]) for k in range(n_steps)] for r in range(loop_runs)]
    per_run, per_run_cpu, final = [], [], []
    for r in range(loop_runs):
        t0, c0 = time.perf_counter(), time.process_time()
        ekf = AugmentedEKF(model, x0, P0_std, q_std, *sig)
        if delayed:
            fus = DelayedFusion(ekf, delay + 1)
            for args in work[r]:
                fus.step(*args)
        else:
            for k, (uk, meas) in enumerate(work[r]):
                if k:
                    ekf.predict(uk)
                ekf.update_many(meas)
        per_run.append(time.perf_counter() - t0)
        per_run_cpu.append(time.process_time() - c0)
        final.append((ekf.x_phys.copy(), np.sqrt(np.diag(ekf.P_phys))))
    # --- the batched filter on all runs
    times, cpu = [], []
    for rep in range(repeats):
        bekf = BatchedEKF(model, x0, P0_std, q_std, *sig, n_runs=n_runs)
        steps = range(n_steps)
        if progress:
            from tqdm import tqdm
            steps = tqdm(steps, desc=f"batched EKF, {n_runs} runs ({rep + 1}/{repeats})", unit="step", leave=False)
        t0, c0 = time.perf_counter(), time.process_time()
        if delayed:
            fus = DelayedFusion(bekf, delay + 1)
            for k in steps:
                arr = [(k - delay, zb[k - delay])] if k >= delay and (k - delay) % interval == 0 else []
                fus.step(u[k], zp[k], arr)
        else:
            for k in steps:
                if k:
                    bekf.predict(u[k])
                bekf.update(z_pout=zp[k], z_bhp=zb[k], q_bhp=u[k, :, 0])
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    xb = bekf.x_phys
    diff = max(float(np.max(np.abs(xb[r] - xf) / (np.abs(xf) + sf))) for r, (xf, sf) in enumerate(final))
    return {"batched": min(times), "per_run": min(per_run), "batched_cpu": min(cpu), "per_run_cpu": min(per_run_cpu),
            "loop": float(sum(per_run)), "loop_runs": loop_runs, "max_diff": diff}


def run_batch_throughput(n_runs=200, n_steps=3000, study_runs=3, progress=True):
    """Wall time of :func:`~mpdlib.studies.montecarlo.run_batch` (all seeds, once) and of one :func:`~mpdlib.studies.estimation.run_study` (fastest of ``study_runs``).

    The whole design-plant study: plant, sensors, filter with rollback (BHP 30 s / 30 s) and recording.
    """
    from mpdlib.studies.montecarlo import run_batch
    from mpdlib.studies.estimation import run_study
    params = dict(system="agr", t_end_s=float(n_steps), bhp_interval_s=30.0, bhp_delay_s=30.0)
    t_study = np.inf
    for s in range(study_runs):
        t0 = time.perf_counter()
        run_study(seed=s, **params)
        t_study = min(t_study, time.perf_counter() - t0)
    t0 = time.perf_counter()
    run_batch(seeds=range(n_runs), progress=progress, store_P=False, **params)
    return time.perf_counter() - t0, t_study


def main():
    per_step, rtf = ekf_step_cost()
    print(f"design-model study (AGR, 3000 s, BHP 30 s/30 s with rollback): "
          f"{1e6 * per_step:.1f} us per 1 s step, {rtf:.0f}x faster than real time")
    R, N = 1000, 3000
    for delayed, what in ((False, "p_out + BHP every step, joint updates"),
                          (True, "BHP every 30 s arriving 30 s late, rollback")):
        b = batched_throughput(R, N, loop_runs=20, delayed=delayed)
        tb, pr, nl = b["batched"], b["per_run"], b["loop_runs"]
        print(f"batched EKF ({what}; AGR, linear friction): {R} runs x {N} steps in {tb:.2f} s "
              f"(best of 3; {1e6 * tb / (R * N):.3f} us per run-step); filterpy loop timed on {nl} runs x {N} "
              f"steps ({b['loop']:.1f} s; fastest run {pr:.2f} s, {1e6 * pr / N:.1f} us per step), scaled per "
              f"run to {R} runs: {pr * R:.0f} s; ratio {pr * R / tb:.0f}x "
              f"(CPU time {b['per_run_cpu'] * R / b['batched_cpu']:.0f}x); "
              f"final states agree to {b['max_diff']:.0e}")
    Rs = 200
    tb, ts = run_batch_throughput(Rs, N, study_runs=3)
    print(f"run_batch (design-plant study, AGR, 3000 s, BHP 30 s/30 s with rollback): {Rs} seeds in {tb:.1f} s "
          f"({tb / Rs * 1e3:.0f} ms per seed); run_study {ts:.2f} s per seed (fastest of 3); ratio {ts * Rs / tb:.0f}x")
    if importlib.util.find_spec("mpdlib.plant.wellsim") is not None:
        from mpdlib.plant.wellsim.bench import realtime_factor
        for n in (100, 200):
            wall, factor, cells = realtime_factor(n_cells=n, t_end=3000.0)
            print(f"wellsim: 3000 s at {cells} volumes in {wall:.2f} s wall, {factor:.0f}x faster than real time")


if __name__ == "__main__":
    main()
