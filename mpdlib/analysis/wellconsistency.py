"""Consistency of the filter against the high-fidelity well: NEES, NIS and ±2σ coverage over many seeds.

:func:`run_case` runs one case (system, telemetry, tuning) for ``R`` seeds at
once: the high-fidelity well is simulated once per configuration and replayed
(:mod:`mpdlib.plant.cache`), the filter is the batched EKF
(:class:`~mpdlib.estimation.batched.BatchedEKF`). Each seed draws its own sensor
noise and its own *flow disturbance*: an unmeasured flow of std ``sigma_q_lpm``
into the riser, white per step as in the design plant. Its effect is superposed
on the recorded well to first order: the level moves by ``Δh = Σ dt ε / A``
(eq. 3.2/3.5) and p_out and BHP by its hydrostatic weight ``(ρ_a - ρ_w) g Δh``
(the rows ``∂p/∂h`` of eqs 3.3-3.4/3.6-3.7). The friction of a few l/min is left
out (below 0.01 bar here).

The statistics are those of :mod:`mpdlib.analysis.consistency` (Bar-Shalom, Li
and Kirubarajan 5.4): the average over the runs of the NEES of (h, ρ_a) (2
degrees of freedom; the friction state has no truth against the well) and of
the normalised BHP error ``e_BHP^2 / σ_BHP^2`` (1 degree of freedom), and of
the NIS, each against its two-sided 95 % chi-square band, over time and per
flow band. Against the well the errors are not zero-mean over the seeds: the
model's mismatch is the same in every run. :func:`summary` therefore also
splits the BHP error into its mean over the seeds (the mismatch) and its
spread (the noise).
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis.consistency import chi2_band
from mpdlib.analysis.metrics import normalised_errors, normalised_innovations
from mpdlib.noise import spawn_runs
from mpdlib.studies.columns import step_std
from mpdlib.studies.schema import Schema, param
from mpdlib.validate import check_real

TELEMETRY = {"continuous": {"bhp_interval_s": 1.0, "bhp_delay_s": 0.0},
             "mud pulse": {"bhp_interval_s": 30.0, "bhp_delay_s": 30.0}}
"""The two telemetry cases: continuous BHP (thesis 7.1) and every 30 s, 30 s late (7.2)."""

FLOW_SPLIT_LPM = 400.0
"""The flow bands: below and above 400 l/min (the thesis's split, section 7.2.1)."""


class FlowDisturbed:
    """A recorded plant with a per-run unmeasured flow into the riser, superposed to first order (module docstring).

    Parameters
    ----------
    plant : object
        ``reset``/``step`` returning scalar outputs (a replayed high-fidelity well).
    model : mpdlib.model.simplified.SimplifiedModel
        For the level rate per flow (eq. 3.2/3.5) and the hydrostatic rows ``∂p/∂h``.
    rngs : list of numpy.random.Generator
        One per run (the plant streams of :func:`mpdlib.noise.spawn_runs`).
    sigma_q : float
        Flow disturbance std per step, m^3/s.
    """

    def __init__(self, plant, model, rngs, sigma_q):
        self.plant, self.model, self.rngs = plant, model, rngs
        self.sigma_q = check_real("sigma_q", sigma_q, lo=0.0, unit="m^3/s")
        self.dh = np.zeros(len(rngs))

    def _apply(self, out):
        out = dict(out)
        x = np.array([out["h"], out["rho_a_hyd"]])
        dp_dh = float(self.model.H_pout(np.r_[x, np.zeros(self.model.friction.n)])[0])
        out["h"] = out["h"] + self.dh
        out["p_out"] = out["p_out"] + dp_dh * self.dh
        out["bhp"] = out["bhp"] + dp_dh * self.dh
        return out

    def reset(self, *u):
        self.dh[:] = 0.0
        return self._apply(self.plant.reset(*u))

    def step(self, dt, *u):
        out = self.plant.step(dt, *u)
        if self.sigma_q > 0.0:
            eps = self.sigma_q * np.array([g.standard_normal() for g in self.rngs])
            self.dh += dt * eps / self.model.well.A
        return self._apply(out)


class _Collect:
    """Per step of a batch: BHP error and std, (h, ρ_a) errors and their NEES."""

    def __init__(self, model, N, R):
        self.model = model
        self.bhp_err, self.bhp_std = np.empty((N, R)), np.empty((N, R))
        self.h_err, self.rho_err, self.h_std, self.rho_std = (np.empty((N, R)) for _ in range(4))
        self.nees_hr = np.empty((N, R))

    def __call__(self, k, out, filt):
        x, P = filt.x_phys, filt.P_phys
        q = out["q_in"]
        self.bhp_err[k] = self.model.bhp(x, q) - out["bhp"]
        self.bhp_std[k] = step_std(self.model, x, P, q)[0]
        e = np.column_stack([x[:, 0] - out["h"], x[:, 1] - out["rho_a"]])
        Phr = P[:, :2, :2]
        self.h_err[k], self.rho_err[k] = e[:, 0], e[:, 1]
        self.h_std[k], self.rho_std[k] = np.sqrt(Phr[:, 0, 0]), np.sqrt(Phr[:, 1, 1])
        self.nees_hr[k] = normalised_errors(e, Phr)


def run_case(system, telemetry, tuning, seeds, cache=None, sigma_q_lpm=5.0, **params):
    """One case for every seed: returns a dict of ``(N, R)`` arrays (SI) and the flows ``q_in_lpm`` ``(N,)``.

    ``params`` go to the study (:class:`~mpdlib.studies.estimation.StudyConfig`),
    e.g. ``t_end_s`` or ``wellsim_cells``; the design model is the incompressible
    one (the batched filter's).
    """
    from mpdlib.studies.build import build_study
    from mpdlib.studies.estimation import StudyConfig
    from mpdlib.studies.loop import Recorder, simulate
    if telemetry not in TELEMETRY:
        raise ValueError(f"telemetry = {telemetry!r}; allowed {list(TELEMETRY)}")
    cfg = StudyConfig.from_params(system=system, plant="wellsim", tuning=tuning, **TELEMETRY[telemetry], **params)
    seeds = [int(s) for s in seeds]
    st = build_study(cfg, cache={} if cache is None else cache, seeds=seeds)
    plant = FlowDisturbed(st.plant, st.simple, spawn_runs(seeds, 2)[0], units.lpm_to_m3s(sigma_q_lpm))
    col = _Collect(st.model, st.n_steps, len(seeds))
    rec = Recorder(store_P=False, on_step=col)
    simulate(plant, st.sensors, st.fusion, st.controller, st.n_steps, cfg.dt_s, rec)
    y, S = rec.innovations()
    nis, nis_dim = normalised_innovations(y, S)
    return {"t_s": np.arange(st.n_steps) * cfg.dt_s, "q_in_lpm": units.m3s_to_lpm(rec.series("q_in")),
            "bhp_err": col.bhp_err, "bhp_std": col.bhp_std, "h_err": col.h_err, "h_std": col.h_std,
            "rho_err": col.rho_err, "rho_std": col.rho_std, "nees_hr": col.nees_hr,
            "nis": nis, "nis_dim": nis_dim, "nis_bhp": y[..., 1] ** 2 / S[..., 1, 1], "n_runs": len(seeds)}


def over_time(c):
    """Averages over the runs per step: ANEES (h, ρ_a), ANEES of BHP, ANIS per measurement, with their bands."""
    R = c["n_runs"]
    anees = np.nanmean(c["nees_hr"], axis=1)
    anees_bhp = np.mean((c["bhp_err"] / c["bhp_std"]) ** 2, axis=1)
    dims = np.sum(c["nis_dim"], axis=1)
    anis = np.where(dims > 0, np.nansum(c["nis"], axis=1) / np.maximum(dims, 1), np.nan)
    return {"anees_hr": anees, "anees_hr_band": chi2_band(2 * R, R), "anees_bhp": anees_bhp,
            "anees_bhp_band": chi2_band(R, R), "anis_per_dim": anis,
            "anis_band": tuple(b / np.maximum(dims, 1) for b in chi2_band(np.maximum(dims, 1), 1)), "nis_dims": dims}


def _inside(v, band):
    """Fraction of the entries of ``v`` inside ``band = (lo, hi)`` (arrays of ``v``'s shape, or scalars)."""
    lo, hi = band
    return float(np.mean((v >= lo) & (v <= hi))) if np.size(v) else float("nan")


def _covered(c, name, sel):
    """Fraction of the steps ``sel`` and runs where ``|error| <= 2 σ`` of state ``name`` (``bhp``, ``h``, ``rho``)."""
    return float(np.mean(np.abs(c[f"{name}_err"][sel]) <= 2 * c[f"{name}_std"][sel]))


def summary(c, after_s=300.0):
    """The case's numbers from ``after_s`` on: coverage, time inside the bands, per flow band, mismatch vs noise."""
    t, q = c["t_s"], c["q_in_lpm"]
    ot = over_time(c)
    after = t >= after_s
    dims = ot["nis_dims"]
    out = {}
    for band, sel in (("all", after), ("low flow", after & (q < FLOW_SPLIT_LPM)),
                      ("normal flow", after & (q >= FLOW_SPLIT_LPM))):
        if not sel.any():
            continue
        have = sel & (dims > 0)
        e = c["bhp_err"][sel]
        out[band] = {
            "steps": int(sel.sum()),
            **{f"{name}_coverage_2sigma": _covered(c, name, sel) for name in ("bhp", "h", "rho")},
            "anees_hr_mean": float(np.nanmean(ot["anees_hr"][sel])),
            "anees_hr_inside_frac": _inside(ot["anees_hr"][sel], ot["anees_hr_band"]),
            "anees_bhp_mean": float(np.mean(ot["anees_bhp"][sel])),
            "anees_bhp_inside_frac": _inside(ot["anees_bhp"][sel], ot["anees_bhp_band"]),
            "anis_per_dim_mean": float(np.nansum(c["nis"][have]) / max(np.sum(dims[have]), 1)),
            "anis_inside_frac": _inside(ot["anis_per_dim"][have], tuple(b[have] for b in ot["anis_band"])),
            "bhp_rmse_bar": float(units.pa_to_bar(np.sqrt(np.mean(e ** 2)))),
            "bhp_mismatch_rms_bar": float(units.pa_to_bar(np.sqrt(np.mean(np.mean(e, axis=1) ** 2)))),
            "bhp_noise_rms_bar": float(units.pa_to_bar(np.sqrt(np.mean(np.var(e, axis=1))))),
            "bhp_std_mean_bar": float(units.pa_to_bar(np.mean(c["bhp_std"][sel]))),
        }
    out["n_runs"] = c["n_runs"]
    return out


# --- the chapter ---------------------------------------------------------------------------------

TUNING_LABELS = {"thesis": "thesis's filter", "bias": "model-error state, covariance matching",
                 "flow_bias": "model-error state, flow-dependent (maximum likelihood)"}
"""How the page names each tuning of :mod:`mpdlib.studies.tuning`."""


@dataclass(frozen=True)
class WellConsistencyChapter(Schema):
    """The ``consistency-wellsim`` chapter's parameters."""

    KIND = "chapter"

    well: str = param("thesis", "the well: a shipped name (mpdlib/wells) or a path to a well file", kind="any")
    well_overrides: dict = param({}, "fields of the well file changed for this study", kind="any")
    n_seeds: int = param(200, "runs per case (seeds first_seed .. first_seed + n_seeds - 1)", lo=2)
    first_seed: int = param(1, "the first seed (the tunings were trained on seeds 9001-9004)", lo=0)
    t_end_s: float = param(3000.0, "length of every run (at least the 300 s warm-up)", "s", lo=300.0, hi=1e5)
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    sigma_q_lpm: float = param(5.0, "unmeasured flow into the riser, std per step", "l/min", lo=0.0, hi=100.0)
    tunings: list = param(["thesis", "bias", "flow_bias"], "the tunings compared", kind="names",
                          choices=tuple(TUNING_LABELS))

    def seeds(self):
        return list(range(self.first_seed, self.first_seed + self.n_seeds))


def run_chapter(ch, progress=None):
    """Every (system, telemetry, tuning) case of the chapter: ``{(system, telemetry, tuning): case}``."""
    out = {}
    for system in ("agr", "ors"):
        cache = {}
        for tel in TELEMETRY:
            for tun in ch.tunings:
                if progress is not None:
                    progress(f"{system} / {tel} / {tun}")
                out[(system, tel, tun)] = run_case(system, tel, tun, ch.seeds(), cache=cache,
                                                   sigma_q_lpm=ch.sigma_q_lpm, t_end_s=ch.t_end_s,
                                                   wellsim_cells=ch.wellsim_cells, well=ch.well,
                                                   well_overrides=dict(ch.well_overrides))
    return out
