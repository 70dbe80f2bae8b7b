"""Sensors: what reaches the rig.

* :mod:`~mpdlib.sensors.telemetry` -- p_out by cable, BHP by mud pulse (sampling,
  delay, gating at low flow, outages, seeded noise);
* :mod:`~mpdlib.sensors.faults` -- faults injected between the plant and the estimator (NaN, inf, a
  spike, a stuck p_out, a sign-flipped flow reading, mis-stamped packets).
"""
