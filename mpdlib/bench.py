"""Benchmarks printed by ``make bench`` (figures, never pass/fail).

Run with ``python -m mpdlib.bench``. Each figure is measured in this run.
"""

import importlib.util
import time

import numpy as np


def ekf_step_cost(n_steps=3000, repeats=3):
    """Wall time per grid step of a full design-model study (plant + sensors + EKF + rollback)."""
    from .runner import run_study
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_study(system="agr", t_end_s=float(n_steps), bhp_interval_s=30.0, bhp_delay_s=30.0)
        best = min(best, time.perf_counter() - t0)
    return best / n_steps, n_steps / best


def main():
    per_step, rtf = ekf_step_cost()
    print(f"design-model study (AGR, 3000 s, BHP 30 s/30 s with rollback): "
          f"{1e6 * per_step:.1f} us per 1 s step, {rtf:.0f}x faster than real time")
    if importlib.util.find_spec("mpdlib.wellsim") is not None:
        from .wellsim.bench import realtime_factor
        for n in (100, 200):
            wall, factor, cells = realtime_factor(n_cells=n, t_end=3000.0)
            print(f"wellsim: 3000 s at {cells} volumes in {wall:.2f} s wall, {factor:.0f}x faster than real time")


if __name__ == "__main__":
    main()
