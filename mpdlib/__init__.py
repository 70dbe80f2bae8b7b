"""mpdlib: estimation and control of a dual-gradient managed pressure drilling system.

A small library behind a reproducible Jupyter Book that re-runs and extends the
2009 NTNU master thesis "Parameter Estimation and Control of a Dual Gradient
Managed Pressure Drilling System".

Everything inside the library is SI (Pa, m, m^3/s, kg/m^3, s). Bar and l/min
appear only at the edges, through :mod:`mpdlib.units`.
"""

__version__ = "0.1.0"
