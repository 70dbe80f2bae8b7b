"""Stability margins of the chapters' BHP loop at three operating points (beyond the thesis).

The loop is the one :func:`mpdlib.studies.control.run_control` closes: the SIMC
PI (tuned on the high-fidelity well's level gain) on the net extraction, sampled
every ``Ts_s``, against the compressible design model linearised at each
operating point (:func:`mpdlib.control.margins.bhp_loop_margins`). The well's
pumps are rate limited with no lag, so in the small-signal linearisation a pump
is a unit gain; the rate limit is a limit, not a lag. The delay is that of the
BHP the controller reads: none for measured BHP or the estimator's BHP (p_out
every second), the mud-pulse delay for raw mud-pulse BHP (shown for contrast;
no chapter feeds it back).
"""

import numpy as np

from mpdlib import units
from mpdlib.control.margins import bhp_loop_margins
from mpdlib.control.tuning import pi_tuning_integrator

OPERATING_POINTS = ((500.0, 0.5), (1000.0, 0.75), (1500.0, 0.95))
"""The three operating points: main-pump flow (l/min) and mud level as a fraction of the riser height."""

BENCHMARK = {"gm_db": 9.1, "pm_deg": 80.0}
"""The open MPD choke-control benchmark's baseline I-P controller (REFERENCE §3)."""


def loop_margins(ctrl_cfg, gain, points=OPERATING_POINTS, delays_s=(0.0, 30.0)):
    """Margins at each operating point and delay: ``[{q_in_lpm, h_m, delay_s, gm_db, pm_deg, w_gc_rad_s,
    crossover_period_s}, ...]``.

    Parameters
    ----------
    ctrl_cfg : mpdlib.studies.control.ControlConfig
        The run's parameters (system, well, ``tau_c_s``, ``Ts_s``).
    gain : float
        The level gain the PI was tuned on, Pa/m^3 (:func:`mpdlib.studies.control.gain_of`).
    points : sequence of (float, float)
        Operating points: main-pump flow (l/min) and level as a fraction of the riser height.
    delays_s : sequence of float
        Delays, s (whole multiples of ``Ts_s``).
    """
    from mpdlib.studies import build
    from mpdlib.studies.estimation import StudyConfig
    c = ctrl_cfg
    cfg = StudyConfig(system=c.system, well=c.well, well_overrides=c.well_overrides, design_model="compressible",
                      dt_s=c.Ts_s, t_end_s=c.Ts_s)
    well = build.well(cfg)
    model = build.design_model(cfg, well)
    est = build.initial_estimate(cfg)
    theta = model.friction.from_linear(est.F_a)
    Kp, Ti = pi_tuning_integrator(-gain, c.tau_c_s, c.Ts_s)
    rows = []
    for q, frac in points:
        q_si, h = units.lpm_to_m3s(q), frac * well.h_r
        x = model.x0(h, model.reference_density(h, est.rho_a), theta, q_si)
        for d in delays_s:
            m = bhp_loop_margins(model, x, q_si, Kp, Ti, c.Ts_s, delay_s=d)
            rows.append({"q_in_lpm": float(q), "h_m": float(h), "delay_s": float(d), "gm_db": float(m.gm_db),
                         "pm_deg": float(m.pm_deg), "w_gc_rad_s": float(m.w_gc),
                         "crossover_period_s": float(2 * np.pi / m.w_gc)})
    return rows


def margins_table(rows):
    """Headers and rows for the page, the benchmark's baseline last."""
    body = [[f"{r['q_in_lpm']:g}", f"{r['h_m']:.0f}", f"{r['delay_s']:g}", f"{r['gm_db']:.1f}", f"{r['pm_deg']:.1f}",
             f"{r['crossover_period_s']:.0f}"] for r in rows]
    body.append(["benchmark baseline (I-P, deepwater well)", "—", "—", f"{BENCHMARK['gm_db']:g}", f"{BENCHMARK['pm_deg']:g}",
                 "—"])
    return ["main-pump flow [l/min]", "mud level [m]", "delay [s]", "gain margin [dB]", "phase margin [°]",
            "crossover period [s]"], body
