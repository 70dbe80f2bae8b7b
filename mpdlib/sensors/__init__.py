"""Sensors: what reaches the rig.

* :mod:`~mpdlib.sensors.telemetry` -- p_out by cable, BHP by mud pulse (sampling,
  delay, gating at low flow, outages, seeded noise).
"""
