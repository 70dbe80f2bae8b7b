"""Control (thesis chapter 8): the PI controller and what turns its output into pump commands.

* :mod:`~mpdlib.control.pi` -- the discrete PI controller (anti-windup, limits, rate limits);
* :mod:`~mpdlib.control.tuning` -- SIMC tuning;
* :mod:`~mpdlib.control.allocation` -- the net extraction split between extraction and fill pump;
* :mod:`~mpdlib.control.feedforward` -- the friction feed-forward for connections;
* :mod:`~mpdlib.control.reference` -- set-point schedules;
* :mod:`~mpdlib.control.regulator` -- BHP pressure control as a component of the loop.
"""
