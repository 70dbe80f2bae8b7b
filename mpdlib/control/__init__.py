"""Control: the PI controller, its tuning, the pump allocation and feed-forward (thesis chapter 8).

* :mod:`~mpdlib.control.pi` -- the PI controller (anti-windup, limits, rate limits) and SIMC tuning.
"""
