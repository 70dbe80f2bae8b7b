"""What a well gives without being told: its linear friction factor, and its initial estimate.

The thesis's well carries its initial estimates (tables 6.2/6.3) and its
design-plant truth in its file. Any other well has them derived here:

* the linear friction factor ``F_a = (BHP(q) - BHP(0)) / q`` at ``q = 1000 l/min``
  of the high-fidelity well at its start level (the definition the thesis's
  muds were calibrated to, :mod:`mpdlib.plant.wellsim.calibration`);
* the density: the mean density of the file's mud at rest in the well's annulus
  and riser, compressed and warmed as the well's static column has it (the
  quantity eq. 3.4's ``rho_a`` stands for; the pit density is up to 2 % off in
  a 9 km well, which eq. 3.3 turns into 50 m of level);
* the level: the one at which eq. 3.3 / 3.6 with that density gives the well's
  p_out at the start (:meth:`mpdlib.model.simplified.SimplifiedModel.level_from_pout`).
"""

from mpdlib import units
from mpdlib.params import MudState

Q_FA = units.lpm_to_m3s(1000.0)
"""Flow of the derived friction factor, m^3/s."""


_STATIC = {}


def static_numbers(spec, system, n_cells=100):
    """The high-fidelity well at its start level, computed once per well, system and grid.

    Returns a dict: ``rho_rest`` (mean mud density at rest, kg/m^3), ``friction``
    (friction at 1000 l/min, Pa) and ``bhp_rest`` (BHP at rest, Pa).
    """
    key = (spec.key(), system, n_cells)
    if key not in _STATIC:
        from mpdlib.plant.wellsim.simulator import WellSimulator
        sim = WellSimulator(system, **spec.wellsim_kwargs(system), n_cells=n_cells, h0=spec.level(system))
        rho_rest = float(sim.outputs()["rho_a"])       # the constructor starts at rest
        c = sim.friction_curve([0.0, Q_FA])
        _STATIC[key] = {"rho_rest": rho_rest, "friction": float(c["friction"][1]), "bhp_rest": float(c["bhp"][0])}
    return _STATIC[key]


def linear_friction(spec, system, n_cells=100):
    """The well's linear friction factor at 1000 l/min and its start level, Pa/(m^3/s) (module docstring)."""
    return static_numbers(spec, system, n_cells)["friction"] / Q_FA


def mean_density(spec, system, n_cells=100):
    """The mean mud density in the well's annulus and riser at rest, kg/m^3 (module docstring)."""
    return static_numbers(spec, system, n_cells)["rho_rest"]


def initial_estimate(spec, system, p_out0=None, design_model=None, h=None, rho=None, fa=None):
    """The filter's initial estimate on ``spec``: given values, else the file's, else derived.

    ``h``, ``rho``, ``fa`` override; ``p_out0`` (Pa, the well's p_out at the start)
    and ``design_model`` (eq. 3.3/3.6) are needed only to derive the level.
    """
    if rho is None:
        rho = spec.value("estimate_rho_kgm3", system) if spec.estimate_rho_kgm3 is not None else \
            mean_density(spec, system)
    if h is None:
        h = spec.level(system, "estimate")
    if h is None:
        if p_out0 is None or design_model is None:
            raise ValueError(f"well {spec.name!r} gives no estimate_surface_depth_m: the initial level is derived "
                             f"from the p_out at the start, which is needed")
        h = float(design_model.level_from_pout(p_out0, rho))
    if fa is None:
        fa = spec.value("estimate_fa", system) if spec.estimate_fa is not None else linear_friction(spec, system)
    return MudState(h=h, rho_a=rho, F_a=fa)


def design_truth(spec, system, h=None, rho=None, fa=None):
    """The design plant's truth on ``spec``: given values, else the file's level, density and friction, else derived."""
    if rho is None:
        rho = spec.value("truth_rho_kgm3", system) if spec.truth_rho_kgm3 is not None else mean_density(spec, system)
    if fa is None:
        fa = spec.value("truth_fa", system) if spec.truth_fa is not None else linear_friction(spec, system)
    return MudState(h=spec.level(system) if h is None else h, rho_a=rho, F_a=fa)


def is_thesis_hydraulics(spec, system):
    """Whether ``spec`` has the thesis's geometry and ``system``'s thesis mud (the compressible model's constants)."""
    from mpdlib.plant.wellsim.fluid import get_mud
    from mpdlib.plant.wellsim.geometry import WellGeometry
    return spec.geometry() == WellGeometry() and spec.mud(system) == get_mud(system)
