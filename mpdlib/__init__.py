"""mpdlib: estimation and control of a dual-gradient managed pressure drilling system.

A small library behind a reproducible Jupyter Book that re-runs and extends the
2009 NTNU master thesis "Parameter Estimation and Control of a Dual Gradient
Managed Pressure Drilling System".

The subpackages follow a study's data flow: :mod:`mpdlib.plant` (the truth) ->
:mod:`mpdlib.sensors` -> :mod:`mpdlib.estimation` (with the design models of
:mod:`mpdlib.model`) -> :mod:`mpdlib.control` -> the pumps, stepped by the one loop
of :mod:`mpdlib.studies`; :mod:`mpdlib.analysis` and :mod:`mpdlib.report` turn
runs into pages. Everything inside the library is SI (Pa, m, m^3/s, kg/m^3, s).
Bar and l/min appear only at the edges, through :mod:`mpdlib.units`.
"""

__version__ = "0.1.0"
