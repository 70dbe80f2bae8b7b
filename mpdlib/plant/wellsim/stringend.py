"""The string side at rest: drill-string valve, the gas above a drained string, and the gel.

Three choices that decide what a dual-gradient well does when the main pump stops
(thesis chapter 2; :mod:`mpdlib.plant.wellsim.hydraulics` solves them):

* **Drill-string valve (DSV).** "A pressure-balanced drill pipe float with a very large
  spring" near the bit. Its law, on the bit face: closed while the pressure difference
  across it (string side minus annulus side, after the nozzles' and the mud's share) is
  below its opening pressure; open, it passes flow with the loss ``dsv_crack + k q|q|``
  (``dsv_open_loss`` at 1000 l/min); it never passes reverse flow (a float). It shuts
  when the flow through it falls below ``dsv_close_flow`` (circulation has stopped) and
  then holds up to ``dsv_crack + dsv_open_margin``: the string's U-tube imbalance and
  what the decompressing string still pushes, so it opens only when the pump raises
  the string pressure again. With ``dsv_crack = None`` it is sized by the simulator to
  hold the U-tube imbalance at the starting level with the standpipe at the rig
  pressure, rounded up to the next 5 bar.
* **No valve.** The string U-tubes: after a stop, mud falls down the string into the
  annulus until the string column balances the annulus, and the level in the string
  drops below the rig. Above it is vacuum at the vapour pressure ``p_vapour`` (``top_gas
  = "vacuum"``: the pump line is closed by the pump's valves) or air at the rig pressure
  (``"air"``: the string is open at a connection). The pump refills it on restart.
* **Gel.** At rest a mud face holds up to its yield capacity ``4 tau L / D_h``; ``tau`` is
  the yield stress ``tau_y`` while flowing and the gel strength
  ``tau_s(t) = tau_y (1 + (gel_ratio - 1)(1 - exp(-t/gel_time)))`` after ``t`` seconds
  at rest (a first-order gel build-up). ``gel_ratio = 1`` (default) has no gel beyond the
  yield stress.
"""

from dataclasses import dataclass, fields, replace

import numpy as np

from mpdlib.units import bar_to_pa, lpm_to_m3s
from mpdlib.validate import check_choice, check_real, reject_unknown

VALVES = ("dsv", "none")
GASES = ("vacuum", "air")
P_VAPOUR = 2.3e3
"""Vapour pressure of water at 20 deg C, Pa: the floor of any pressure in the well."""
DSV_Q_REF = lpm_to_m3s(1000.0)
"""Flow at which ``dsv_open_loss`` is stated, m^3/s."""
CRACK_STEP = bar_to_pa(5.0)
"""The automatic cracking pressure is rounded up to a multiple of this (Pa)."""


@dataclass(frozen=True)
class StringEnd:
    """String-side settings (see the module docstring); SI units.

    Attributes
    ----------
    valve : {"dsv", "none"}
    dsv_crack : float or None
        Cracking pressure of the DSV (Pa); ``None`` = sized automatically.
    dsv_open_loss : float
        Additional loss of the open DSV at 1000 l/min (Pa); quadratic in the flow.
    dsv_close_flow : float
        The open valve shuts when its flow falls below this (m^3/s, at pit conditions).
    dsv_open_margin : float
        The shut valve opens when the pressure across it exceeds ``dsv_crack`` by this (Pa).
    top_gas : {"vacuum", "air"}
        What fills a drained string above the mud.
    p_vapour : float
        Vapour pressure (Pa): the pressure of the vacuum, and the floor of the model.
    gel_ratio : float
        Gel strength over yield stress after a long rest (>= 1).
    gel_time : float
        Time constant of the gel build-up (s).
    """

    valve: str = "dsv"
    dsv_crack: float = None
    dsv_open_loss: float = bar_to_pa(1.0)
    dsv_close_flow: float = lpm_to_m3s(5.0)
    dsv_open_margin: float = bar_to_pa(5.0)
    top_gas: str = "vacuum"
    p_vapour: float = P_VAPOUR
    gel_ratio: float = 1.0
    gel_time: float = 600.0

    def __post_init__(self):
        check_choice("valve", self.valve, VALVES)
        check_choice("top_gas", self.top_gas, GASES)
        if self.dsv_crack is not None:
            check_real("dsv_crack", self.dsv_crack, lo=0.0, hi=bar_to_pa(1000.0), unit="Pa")
        check_real("dsv_open_loss", self.dsv_open_loss, lo=0.0, hi=bar_to_pa(100.0), unit="Pa at 1000 l/min")
        check_real("dsv_close_flow", self.dsv_close_flow, lo=0.0, hi=lpm_to_m3s(200.0), unit="m^3/s")
        check_real("dsv_open_margin", self.dsv_open_margin, lo=0.0, hi=bar_to_pa(100.0), unit="Pa")
        check_real("p_vapour", self.p_vapour, lo=0.0, hi=bar_to_pa(1.0), lo_open=True, unit="Pa")
        check_real("gel_ratio", self.gel_ratio, lo=1.0, hi=20.0, unit="(gel strength / yield stress)")
        check_real("gel_time", self.gel_time, lo=0.0, hi=1e6, lo_open=True, unit="s")

    def gas_pressure(self, p0):
        """Pressure above a drained string (Pa): the vapour pressure, or the rig pressure ``p0`` for air."""
        return self.p_vapour if self.top_gas == "vacuum" else max(p0, self.p_vapour)

    def dsv_k(self, rho):
        """Coefficient ``k`` of the open-valve loss ``k w|w|/rho`` (w mass flow, kg/s), from ``dsv_open_loss``.

        ``k w|w|/rho = k rho q|q|``, so ``k = dsv_open_loss / (rho q_ref**2)`` at the density ``rho``.
        """
        return self.dsv_open_loss / (rho * DSV_Q_REF ** 2)

    def gel_factor(self, rest_time):
        """Gel strength over yield stress after ``rest_time`` s at rest, ``1 + (r - 1)(1 - exp(-t/t_g))``."""
        t = np.asarray(rest_time, dtype=float)
        return 1.0 + (self.gel_ratio - 1.0) * -np.expm1(-t / self.gel_time)

    def with_(self, **kw):
        """Copy with fields replaced (validated again); unknown names are refused."""
        reject_unknown("string field", kw, {f.name for f in fields(self)})
        return replace(self, **kw)
