"""The sensor-faults chapter: each fault of the reliability review, for AGR and ORS, against the high-fidelity well.

Every run is the estimation study of the mud-pulse case (BHP every 30 s, 30 s late; the compressible design
model; the chapters' default tuning) with one fault injected between the plant and the estimator
(:mod:`mpdlib.sensors.faults`), once with the live-data guard (:mod:`mpdlib.estimation.guard`) and once without.
The well is recorded once per system (the plant cache): a fault changes what the estimator is given, never the
well, so every run of a system replays the same well.

:data:`FAULTS` are the review's faults; :func:`run_chapter` runs them; :func:`chapter_metrics` gives the
metrics file's ``agr`` and ``ors`` entries, one per fault: ``max_bhp_err_bar``, ``flagged``, ``flag_delay_s``,
``run_completed`` (and more).
"""

from dataclasses import dataclass

from mpdlib.studies.schema import Schema, param

FAULTS = {
    "nan": ["nan", 1900.0, 1960.0, "pout"],
    "inf": ["inf", 1900.0, 2000.0, "bhp"],
    "spike": ["spike", 1900.0, 1901.0, "pout"],
    "stuck": ["stuck", 1900.0, 2500.0, "pout"],
    "negative_flow": ["negative_flow", 1900.0, 2200.0, "q_in"],
    "bad_stamp": ["bad_stamp", 1900.0, 2000.0, "bhp"],
}
"""The review's faults, ``[kind, t0_s, t1_s, sensor]``: NaN in p_out for 60 s, +inf BHP packets for 100 s, one
50-bar p_out spike, p_out stuck for 600 s (through the flow step down at 2400 s), q_in sign-flipped for 300 s, and
mis-stamped BHP packets. They start at 1900 s, on the nominal profile's 1300 l/min plateau, where the fault-free
BHP error is small, so the error a fault leaves is the fault's."""

BASE = {"plant": "wellsim", "design_model": "compressible", "flow_profile": "nominal", "bhp_interval_s": 30.0,
        "bhp_delay_s": 30.0}
"""The set-up of every run: the mud-pulse case of thesis 7.2 against our well."""


@dataclass(frozen=True)
class SensorFaultsChapter(Schema):
    """Parameters of the sensor-faults chapter."""

    KIND = "sensor-faults"

    systems: list = param(["agr", "ors"], "the systems to run", choices=("agr", "ors"), kind="names")
    t_end_s: float = param(3000.0, "length of every run (the faults end by 2500 s)", "s", lo=2600.0, hi=1e6)
    seed: int = param(1, "seed of the sensor noise", lo=0)
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    unguarded: bool = param(True, "also run every fault without the guard (what the review measured)")

    def __post_init__(self):
        super().__post_init__()
        if not self.systems:
            raise ValueError(f"systems = {self.systems!r}: allowed a non-empty list of 'agr', 'ors'")

    def params(self, system, fault=None, guard="on"):
        """The :func:`~mpdlib.studies.estimation.run_study` parameters of one run."""
        return {**BASE, "system": system, "t_end_s": self.t_end_s, "seed": self.seed,
                "wellsim_cells": self.wellsim_cells, "guard": guard,
                "faults": [list(fault)] if fault is not None else []}


def run_one(cfg, system, name, guard, cache):
    """One run; an exception is the result (``run_completed`` False, with its message), never the chapter's end."""
    from mpdlib.studies.estimation import run_study
    fault = FAULTS[name] if name is not None else None
    try:
        return run_study(cache=cache, **cfg.params(system, fault, guard)), None
    except Exception as exc:  # noqa: BLE001 - the review asks whether the run completes
        return None, f"{type(exc).__name__}: {exc}"


def run_chapter(cfg, progress=None):
    """Every run: ``{(system, fault or "clean", "guarded" | "unguarded"): (StudyResult or None, error or None)}``."""
    out = {}
    for system in cfg.systems:
        cache = {}
        for guard in ("on", "off") if cfg.unguarded else ("on",):
            for name in (None, *FAULTS):
                if progress is not None:
                    progress(f"{system} / {name or 'clean'} / guard {guard}")
                out[(system, name or "clean", "guarded" if guard == "on" else "unguarded")] = \
                    run_one(cfg, system, name, guard, cache)
    return out


def added_error_bar(res, clean, t0, t1, after_s=600.0):
    """The largest ``|BHP estimate - fault-free estimate|`` from ``t0`` to ``t1 + after_s``, bar: the error the
    fault itself adds (the two runs see the same well and the same noise)."""
    import numpy as np
    a, b = res.table, clean.table
    w = (a["t_s"] >= t0) & (a["t_s"] <= t1 + after_s)
    d = np.abs(a["bhp_est_bar"][w] - b["bhp_est_bar"][w])
    return float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")


def fault_entry(res, err, name, clean=None):
    """The metrics entry of one fault run (the review's keys first); ``clean``: the fault-free run of the same
    system and guard, for ``added_bhp_err_bar``."""
    if res is None:
        return {"run_completed": False, "error": err, "max_bhp_err_bar": None, "flagged": False,
                "flag_delay_s": None}
    f = res.metrics["faults"][0]
    added = added_error_bar(res, clean, f["t0_s"], f["t1_s"]) if clean is not None else None
    return {"run_completed": True, "max_bhp_err_bar": f["bhp_max_after_bar"], "added_bhp_err_bar": added,
            "flagged": bool(f["flagged"]),
            "flag_delay_s": f["flag_delay_s"] if f["flagged"] else None,
            "outside_2sigma_after_flag_s": f["outside_2sigma_after_flag_s"],
            "bhp_coverage_2sigma_after": f["bhp_coverage_2sigma_after"],
            "window_s": [f["t0_s"], f["t1_s"]], "sensor": f["sensor"], "kind": name}


def chapter_metrics(runs, cfg):
    """``{system: {fault: entry}}`` for the guarded runs, and the same under ``unguarded`` (the review's baseline)."""
    out = {}
    for system in cfg.systems:
        out[system] = {n: fault_entry(*runs[(system, n, "guarded")], n, runs[(system, "clean", "guarded")][0])
                       for n in FAULTS}
        if cfg.unguarded:
            out.setdefault("unguarded", {})[system] = {
                n: fault_entry(*runs[(system, n, "unguarded")], n, runs[(system, "clean", "unguarded")][0])
                for n in FAULTS}
        clean, _ = runs[(system, "clean", "guarded")]
        if clean is not None:
            out.setdefault("clean", {})[system] = {k: clean.metrics.get(k) for k in (
                "bhp_rmse_high_flow_bar", "bhp_max_high_flow_bar", "bhp_coverage_2sigma", "rejected_pout_n",
                "rejected_bhp_n")}
    return out


TARGETS = {"nan": 0.5, "inf": 0.5, "spike": 0.5, "negative_flow": 2.0}
"""The issue's targets on the largest BHP error, bar (the guarded run)."""

STUCK_FLAG_S = 60.0
"""A stuck p_out must be flagged within this time, s."""

OUTSIDE_AFTER_FLAG_S = 60.0
"""After its flag, a fault may leave the true BHP outside the filter's ±2σ for at most this long, s."""


def targets_met(entry, name):
    """Whether a guarded fault entry meets the issue's target: the run completes, the fault is flagged (within
    :data:`STUCK_FLAG_S` for ``stuck``, at once for ``negative_flow``), the error stays within :data:`TARGETS`, and
    after the flag the true BHP is outside ±2σ for at most :data:`OUTSIDE_AFTER_FLAG_S`."""
    if not entry["run_completed"]:
        return False
    ok = entry["flagged"] or name in ("nan", "inf", "spike")     # a rejected sample needs no alarm
    if name == "stuck":
        ok = ok and entry["flag_delay_s"] is not None and entry["flag_delay_s"] <= STUCK_FLAG_S
    if name == "negative_flow":
        ok = ok and entry["flag_delay_s"] is not None and entry["flag_delay_s"] <= 1.0
    if name in TARGETS:
        ok = ok and entry["max_bhp_err_bar"] is not None and entry["max_bhp_err_bar"] < TARGETS[name]
    outside = entry.get("outside_2sigma_after_flag_s")
    return ok and (outside is None or outside <= OUTSIDE_AFTER_FLAG_S)
