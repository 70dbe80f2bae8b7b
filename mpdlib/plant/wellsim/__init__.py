"""High-fidelity transient well simulator standing in for WeMod (issue 3).

Modules, one role each:

* :mod:`~mpdlib.plant.wellsim.geometry` -- validated well, string and riser geometry;
* :mod:`~mpdlib.plant.wellsim.fluid` -- mud density rho(p, T), rheology, temperature profile, mud sets;
* :mod:`~mpdlib.plant.wellsim.rheology` -- Herschel–Bulkley friction (exact laminar law, API RP 13D blend),
  split into yield capacity and viscous part, and bit nozzles;
* :mod:`~mpdlib.plant.wellsim.stringend` -- drill-string valve, gas above a drained string, gel;
* :mod:`~mpdlib.plant.wellsim.config` -- system, pump limits and constants;
* :mod:`~mpdlib.plant.wellsim.grid` -- the finite-volume grid along the flow path;
* :mod:`~mpdlib.plant.wellsim.riser` -- the static compressible riser column;
* :mod:`~mpdlib.plant.wellsim.pumps` -- saturating, rate-limited pumps;
* :mod:`~mpdlib.plant.wellsim.hydraulics` -- implicit-Euler residual with stick-slip friction and the string
  top, banded Jacobian, semismooth Newton, steady state;
* :mod:`~mpdlib.plant.wellsim.simulator` -- :class:`WellSimulator`: stepping, outputs, profiles;
* :mod:`~mpdlib.plant.wellsim.calibration` -- how the mud sets were fitted, and a report;
* :mod:`~mpdlib.plant.wellsim.plant` -- :class:`WellSimPlant` for the study runner;
* :mod:`~mpdlib.plant.wellsim.bench` -- real-time factor.
"""

from mpdlib.plant.wellsim.config import PumpSpec, WellSimConfig
from mpdlib.plant.wellsim.fluid import Mud, TemperatureProfile, agr_mud, get_mud, ors_mud
from mpdlib.plant.wellsim.geometry import WellGeometry
from mpdlib.plant.wellsim.plant import OUTPUT_KEYS, WellSimPlant
from mpdlib.plant.wellsim.simulator import WellLevelError, WellSimulator, friction_curve
from mpdlib.plant.wellsim.stringend import StringEnd

__all__ = ["Mud", "OUTPUT_KEYS", "PumpSpec", "TemperatureProfile", "WellGeometry", "WellLevelError",
           "StringEnd", "WellSimConfig", "WellSimPlant", "WellSimulator", "agr_mud", "friction_curve", "get_mud", "ors_mud"]
