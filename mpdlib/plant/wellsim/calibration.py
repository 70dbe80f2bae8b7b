"""Calibration of the two mud sets against the thesis's pressure levels, and its report.

Targets (thesis tables 6.2, 6.3 and REFERENCE §1), at the thesis levels
h = 2120 m (AGR, 30 m of seawater above the mud) and h = 2020 m (ORS):

* BHP at q_in = 1000 l/min of ``BHP_TARGET`` = 1670 bar (the thesis's BHP band is
  about 1635–1680 bar; the brief asks for 1660–1680 bar);
* the effective linear friction ``F_a = (BHP(q) - BHP(0)) / q`` at q = 1000 l/min
  equal to the thesis's F_a: 3.41e7 Pa/(m^3/s) for AGR (5.68 bar) and 1.3e8
  Pa/(m^3/s) for ORS (21.7 bar). This is annulus friction as seen in the BHP.

Method (:func:`calibrate_mud`): with the mud type fixed (``beta``, ``alpha``,
``tau_y``, ``n``), the consistency ``K`` is solved for the friction target and
then the pit density ``rho_ref`` for the BHP target, both with
:func:`scipy.optimize.brentq` on the simulator's own steady state; two passes
settle the weak coupling. :func:`calibration_report` evaluates any mud.

Because the mud is compressed (up to ~8 % at the bit) and thermally expanded
(~ -8 % at 216 deg C for the OBM), the pit density ``rho_ref`` is not the mean
in-situ density; the report gives the mean annulus density ``rho_a`` too.
"""

from scipy.optimize import brentq

from mpdlib.units import bar_to_pa, lpm_to_m3s, pa_to_bar
from mpdlib.plant.wellsim.config import THESIS_LEVEL, check_system
from mpdlib.plant.wellsim.fluid import get_mud
from mpdlib.plant.wellsim.simulator import WellSimulator

BHP_TARGET = bar_to_pa(1670.0)
"""BHP at 1000 l/min at the thesis level, Pa."""

Q_REF = lpm_to_m3s(1000.0)
"""Flow at which F_a is defined, m^3/s."""

FA_TARGET = {"agr": 3.41e7, "ors": 1.3e8}
"""Linear friction factors of tables 6.2 and 6.3, Pa per m^3/s."""


def calibration_report(system, mud=None, config=None, n_cells=200):
    """Steady pressures of ``mud`` at the thesis level, at 0 and 1000 l/min.

    Returns
    -------
    dict
        ``system``, ``h`` (m), ``bhp_static``, ``bhp_ref`` (Pa, at 0 and 1000 l/min),
        ``friction_ref`` (Pa), ``F_a`` (Pa/(m^3/s)), ``p_out`` (Pa), ``rho_a``
        (mean annulus density at rest, kg/m^3), ``p_standpipe_ref`` (Pa), and
        the same pressures in bar with suffix ``_bar``.
    """
    system = check_system(system)
    sim = WellSimulator(system, mud=mud, config=config, n_cells=n_cells, h0=THESIS_LEVEL[system])
    rho_a = sim.outputs()["rho_a"]
    c = sim.friction_curve([0.0, Q_REF])
    rep = {
        "system": system, "h": THESIS_LEVEL[system], "mud": sim.mud,
        "bhp_static": c["bhp"][0], "bhp_ref": c["bhp"][1], "friction_ref": c["friction"][1],
        "F_a": c["friction"][1] / Q_REF, "p_out": c["p_out"][1], "rho_a": rho_a,
        "p_standpipe_ref": c["p_standpipe"][1],
    }
    for k in ("bhp_static", "bhp_ref", "friction_ref", "p_out", "p_standpipe_ref"):
        rep[k + "_bar"] = pa_to_bar(rep[k])
    return rep


def calibrate_mud(system, base=None, bhp_target=BHP_TARGET, fa_target=None, config=None, n_cells=200,
                  passes=2):
    """Fit ``K`` and ``rho_ref`` of ``base`` (default: the system's mud) to the targets.

    Returns the calibrated :class:`~mpdlib.plant.wellsim.fluid.Mud` (unrounded).
    """
    system = check_system(system)
    mud = get_mud(system) if base is None else base
    fa_target = FA_TARGET[system] if fa_target is None else fa_target

    def rep(m):
        return calibration_report(system, m, config, n_cells)

    for _ in range(passes):
        K = brentq(lambda K: rep(mud.with_(K=K))["F_a"] - fa_target, 1e-3, 20.0, rtol=1e-10)
        mud = mud.with_(K=K)
        rho = brentq(lambda r: rep(mud.with_(rho_ref=r))["bhp_ref"] - bhp_target, 1500.0, 2200.0, rtol=1e-12)
        mud = mud.with_(rho_ref=rho)
    return mud
