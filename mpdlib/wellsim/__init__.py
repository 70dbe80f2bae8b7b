"""High-fidelity transient well simulator standing in for WeMod (issue 3).

Modules, one role each:

* :mod:`~mpdlib.wellsim.geometry` -- validated well, string and riser geometry;
* :mod:`~mpdlib.wellsim.fluid` -- mud density rho(p, T), rheology, temperature profile, mud sets;
* :mod:`~mpdlib.wellsim.rheology` -- API RP 13D Herschel–Bulkley friction and bit nozzles;
* :mod:`~mpdlib.wellsim.config` -- system, pump limits and constants;
* :mod:`~mpdlib.wellsim.grid` -- the finite-volume grid along the flow path;
* :mod:`~mpdlib.wellsim.riser` -- the static compressible riser column;
* :mod:`~mpdlib.wellsim.pumps` -- saturating, rate-limited pumps;
* :mod:`~mpdlib.wellsim.model` -- implicit-Euler residual, banded Jacobian, steady state;
* :mod:`~mpdlib.wellsim.simulator` -- :class:`WellSimulator`: stepping, outputs, profiles;
* :mod:`~mpdlib.wellsim.calibration` -- how the mud sets were fitted, and a report;
* :mod:`~mpdlib.wellsim.plant` -- :class:`WellSimPlant` for the study runner;
* :mod:`~mpdlib.wellsim.bench` -- real-time factor.
"""

from .config import PumpSpec, WellSimConfig
from .fluid import Mud, TemperatureProfile, agr_mud, get_mud, ors_mud
from .geometry import WellGeometry
from .plant import OUTPUT_KEYS, WellSimPlant
from .simulator import WellLevelError, WellSimulator, friction_curve

__all__ = ["Mud", "OUTPUT_KEYS", "PumpSpec", "TemperatureProfile", "WellGeometry", "WellLevelError",
           "WellSimConfig", "WellSimPlant", "WellSimulator", "agr_mud", "friction_curve", "get_mud", "ors_mud"]
