"""Herschel–Bulkley parameters from Fann viscometer readings (API RP 13D).

A mud report gives the dial readings of a six-speed Fann 35 viscometer at 600,
300, 200, 100, 6 and 3 rpm. With the standard R1-B1 geometry and F1 spring a
dial reading of ``theta`` degrees is a shear stress of ``1.066 theta`` lbf/100 ft²
(``0.511 theta`` Pa) at a shear rate of ``1.7023 N`` 1/s for ``N`` rpm (511 1/s at
300 rpm, 1022 1/s at 600 rpm). API RP 13D (2010) fits the Herschel–Bulkley law
``tau = tau_y + K gamma^n`` through them as:

    tau_y = 2 R3 - R6                                   (the low-shear yield stress)
    n     = 3.32 log10((R600 - tau_y) / (R300 - tau_y))
    K     = (R300 - tau_y) / 511^n

with the readings and ``tau_y`` in dial degrees, converted to Pa by ``0.511``.
The 200 and 100 rpm readings are not used by these formulas; they are checked
to lie between their neighbours, as readings of a shear-thinning mud do.
"""

import math

from mpdlib.validate import check_real

PA_PER_DEGREE = 0.511
"""Shear stress of one dial degree (R1-B1, F1 spring), Pa: 1.066 lbf/100 ft²."""

SHEAR_RATE_PER_RPM = 1.7023
"""Shear rate at the bob per rpm of the sleeve (R1-B1), 1/s."""

READINGS = ("r600", "r300", "r200", "r100", "r6", "r3")
"""The six readings, in dial degrees, fastest first."""


def herschel_bulkley(readings):
    """``(tau_y [Pa], K [Pa s^n], n)`` from the Fann readings (a dict with the keys of :data:`READINGS`).

    Raises
    ------
    ValueError
        For a missing or unknown reading, a reading out of order (each must not
        exceed the next faster one), or readings that give no yield stress below
        R300 or a flow index outside (0, 1].
    """
    if not isinstance(readings, dict):
        raise ValueError(f"Fann readings {readings!r} must be a mapping of {list(READINGS)} in dial degrees")
    unknown = sorted(set(readings) - set(READINGS))
    missing = [r for r in READINGS if r not in readings]
    if unknown or missing:
        raise ValueError(f"Fann readings: unknown {unknown}, missing {missing}; give exactly {list(READINGS)}")
    r = {k: check_real(k, readings[k], lo=0.0, hi=300.0, lo_open=True, unit="dial degrees") for k in READINGS}
    for fast, slow in zip(READINGS[:-1], READINGS[1:]):
        if r[slow] > r[fast]:
            raise ValueError(f"Fann readings: {slow} = {r[slow]:g} exceeds {fast} = {r[fast]:g}; a slower speed "
                             f"reads at most what the faster one does")
    tau_y = 2.0 * r["r3"] - r["r6"]
    if tau_y < 0.0:
        raise ValueError(f"Fann readings: 2 r3 - r6 = {tau_y:g} < 0; allowed: r6 <= 2 r3 (a yield stress >= 0)")
    if not r["r300"] > tau_y:
        raise ValueError(f"Fann readings: r300 = {r['r300']:g} does not exceed the yield stress {tau_y:g} degrees")
    n = 3.32 * math.log10((r["r600"] - tau_y) / (r["r300"] - tau_y))
    if not 0.0 < n <= 1.0:
        raise ValueError(f"Fann readings give the flow index n = {n:.3f}; allowed range (0, 1] "
                         f"(r600 - tau_y must lie within 1 and 2 times r300 - tau_y)")
    K = (r["r300"] - tau_y) / 511.0 ** n
    return tau_y * PA_PER_DEGREE, K * PA_PER_DEGREE, n
