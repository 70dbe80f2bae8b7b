#!/usr/bin/env python3
"""An example parameter sweep (``make sweep``): estimation on the design plant.

    python tools/sweep_example.py [--out build/sweeps/example.jsonl] [--executor dask|local]
                                  [--address tcp://host:8786] [--n-workers N] [--seeds 3] [--fresh]

Grid: the friction factor's initial std ``fric_std_rel`` in {1e-3, 0.05, 0.5}
times the BHP telemetry (interval, delay) in {(1 s, 0 s), (30 s, 30 s)}, 3 seeds
each, 1200 s runs: 18 runs, on a dask ``LocalCluster`` (one process per core)
unless ``--address`` names a scheduler or ``--executor local`` runs them here.

The rows go to one JSON-lines table; a second call runs only what is missing
(``--fresh`` deletes the table first). Prints what ran and, per grid point, the
mean and std over the seeds of a few metrics.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

GRID = {
    "fric_std_rel": [1e-3, 0.05, 0.5],
    ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)],
}
BASE = {"plant": "design", "t_end_s": 1200.0}
METRICS = ["bhp_rmse_bar", "bhp_rmse_steady_bar", "fqref_err_final_rel", "fqref_std_final_bar", "n_rollbacks"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "build" / "sweeps" / "example.jsonl"), help="the table (JSON lines)")
    ap.add_argument("--executor", choices=("dask", "local"), default="dask")
    ap.add_argument("--address", default=None, help="dask scheduler address (default: a LocalCluster)")
    ap.add_argument("--n-workers", type=int, default=None, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per grid point (0..N-1)")
    ap.add_argument("--fresh", action="store_true", help="delete the table first (run everything again)")
    args = ap.parse_args(argv)

    import pandas as pd

    from mpdlib.studies.sweep import run_sweep, summarize

    out = Path(args.out)
    if args.fresh and out.exists():
        out.unlink()
    rep = run_sweep("estimation", out, base=BASE, grid=GRID, n_seeds=args.seeds, executor=args.executor,
                    address=args.address, n_workers=args.n_workers)
    print(f"sweep: {rep.n_runs} runs, {rep.n_skipped} already in the table, {rep.n_submitted} run now "
          f"({rep.n_ok} ok, {rep.n_failed} failed) in {rep.wall_s:.1f} s -> {out}")
    s = summarize(rep, by=["bhp_interval_s", "bhp_delay_s", "fric_std_rel"], metrics=METRICS)
    if len(s):
        table = s[["n_ok"]].copy()
        for m in METRICS:   # one column per metric: mean +- std over the seeds
            table[m] = [f"{a:.4g} +- {b:.2g}" for a, b in zip(s[f"{m}_mean"], s[f"{m}_std"])]
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            print("mean +- std over the seeds, per grid point:")
            print(table.to_string())
    failed = [r for r in rep.rows() if r["status"] != "ok"]
    for r in failed:
        print(f"failed {r['key']} {r['params']} seed {r['seed']}: {r['error'].splitlines()[0]}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
