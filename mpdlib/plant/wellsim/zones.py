"""Influx from a reservoir zone and loss to a fractured zone in the open annulus.

Thesis section 9.2 leaves influx and loss out of the simulations; this module adds them
to the high-fidelity well. A zone sits at a depth ``z`` of the annulus (between the
extraction pump and the bit) and exchanges fluid with the annulus cell that contains
it, at the pressure ``p_z = p_k + G_k (z - z_k)`` of that cell (``z_k`` its centre), with
``G_k`` the pressure gradient between the cell and its neighbour at the start of the step
(hydrostatics and friction; lagged by one step, so the Jacobian stays tridiagonal):

* an **influx zone** (reservoir pressure ``p_res``, productivity index ``PI``) lets in the
  reservoir liquid, of density ``rho_x`` at the zone, while the well is underbalanced::

      q_x = PI max(p_res - p_z, 0),        mass rate  rho_x q_x;

* a **loss zone** (fracture pressure ``p_frac``, injectivity index ``II``) takes the
  annulus fluid (mud and any influx in the cell, at the cell's mixture density
  ``rho_k``) while the well is above the fracture pressure::

      q_l = II max(p_z - p_frac, 0),       mass rate  rho_k q_l.

Each zone is closed before ``t_open`` (the time the bit drills into it; 0: open from the
start). Below the threshold the exchange is exactly zero. The rates are the linear
(Darcy) inflow-performance relation of a liquid; a gas kick is not modelled.

**The influx liquid in the well.** It is tracked by its mass ``m_x,k`` in each cell
(the influx tracer), carried with the face mass flows at the upstream cell's mass
fraction ``X = m_x/m``. It has the mud's compressibility and is lighter than the mud by
``Delta rho`` at the zone; so a cell of volume ``V`` at pressure ``p`` holding mass ``m`` of
which ``m_x`` is influx obeys ::

      m = V rho_mud(p, T) - kappa m_x,     kappa = Delta rho / rho_x,

which is exact for two liquids of equal compressibility with volumes that add. The
influx therefore takes its own volume in the well (it pushes out as much mud volume as it
occupies) and lightens the column above the zone. Influx that reaches the riser is
counted (``influx_riser_kg``) and then treated as mud there: the riser column holds one
liquid. The annulus of the thesis's well holds 433 m^3, nearly five hours of flow at
1500 l/min, so the influx of a kick at the bit stays in the annulus for the hour a detection
run lasts.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib.validate import check_real

_P_MAX = 2.0e8     # Pa (2000 bar): the pressures a zone may be given
_INDEX_MAX = 1e-6  # m^3/s per Pa: 360 m^3/h per bar, far above any liquid reservoir


def _check_zone(zone, pressure, index):
    """The fields every zone has: depth, its threshold pressure, its index and its opening time."""
    check_real("depth", zone.depth, lo=0.0, lo_open=True, unit="m")
    check_real(pressure, getattr(zone, pressure), lo=0.0, hi=_P_MAX, lo_open=True, unit="Pa")
    check_real(index, getattr(zone, index), lo=0.0, hi=_INDEX_MAX, unit="m^3/s per Pa")
    check_real("t_open", zone.t_open, lo=0.0, unit="s")


@dataclass(frozen=True)
class InfluxZone:
    """A reservoir zone: liquid flows in while the well pressure there is below ``p_res``.

    Attributes
    ----------
    depth : float
        Depth below the rig, m; inside the open annulus (pump depth, total depth].
    p_res : float
        Reservoir pressure, Pa.
    pi : float
        Productivity index, m^3/s per Pa (0: the zone is sealed).
    rho : float
        Density of the reservoir liquid at the zone, kg/m^3; at most the mud's there.
    t_open : float
        Time the zone opens (s); closed before.
    """

    depth: float
    p_res: float
    pi: float
    rho: float = 1030.0
    t_open: float = 0.0

    def __post_init__(self):
        _check_zone(self, "p_res", "pi")
        check_real("rho", self.rho, lo=500.0, hi=2500.0, unit="kg/m^3")


@dataclass(frozen=True)
class LossZone:
    """A weak zone: the annulus fluid flows out while the well pressure there is above ``p_frac``.

    Attributes
    ----------
    depth : float
        Depth below the rig, m; inside the open annulus (pump depth, total depth].
    p_frac : float
        Fracture (loss) pressure, Pa.
    ii : float
        Injectivity index, m^3/s per Pa (0: no loss).
    t_open : float
        Time the zone opens (s); closed before.
    """

    depth: float
    p_frac: float
    ii: float
    t_open: float = 0.0

    def __post_init__(self):
        _check_zone(self, "p_frac", "ii")


def check_zones(zones):
    """The zones as a tuple of :class:`InfluxZone` / :class:`LossZone`; at most one influx liquid."""
    if zones is None:
        return ()
    zones = tuple(zones)
    for i, z in enumerate(zones):
        if not isinstance(z, (InfluxZone, LossZone)):
            raise ValueError(f"zones[{i}] = {z!r} is not an InfluxZone or a LossZone")
    rhos = {z.rho for z in zones if isinstance(z, InfluxZone)}
    if len(rhos) > 1:
        raise ValueError(f"zones: influx liquids of densities {sorted(rhos)} kg/m^3; the tracer carries one "
                         f"influx liquid, so all influx zones must have the same rho")
    return zones


class ZoneExchange:
    """The zones of one well on its grid: cells, rates and their slopes (module docstring).

    Parameters
    ----------
    zones : sequence of InfluxZone or LossZone
    grid : Grid
    rho_mud_zone : callable
        ``rho_mud_zone(p, z)``: the mud's density at pressure ``p`` and depth ``z`` (its temperature there).
    g : float
    """

    def __init__(self, zones, grid, rho_mud_zone, g, c1):
        self.zones = check_zones(zones)
        ns = grid.n_string
        z_edges = 2.0 * grid.s_edges[ns] - grid.s_edges[ns:]     # annulus edges, z = 2 d - s: bit up to the pump
        self.cell = np.empty(len(self.zones), dtype=int)
        self.dz = np.empty(len(self.zones))
        for i, zone in enumerate(self.zones):
            if not z_edges[-1] < zone.depth <= z_edges[0]:
                raise ValueError(f"zones[{i}].depth = {zone.depth:g} m is outside the open annulus; allowed range "
                                 f"({z_edges[-1]:g}, {z_edges[0]:g}] m below the rig")
            j = int(np.searchsorted(-z_edges, -zone.depth, side="right")) - 1   # z_edges[j+1] < depth <= z_edges[j]
            self.cell[i] = ns + j
            self.dz[i] = zone.depth - grid.z_cell[ns + j]
        # the neighbour for the gradient: the cell above, or for the top annulus cell the one below
        self.other = np.where(self.cell + 1 < grid.n_cells, self.cell + 1, self.cell - 1)
        self.dz_other = grid.z_cell[self.cell] - grid.z_cell[self.other]
        self.grad = np.zeros(len(self.zones))
        self.g, self.c1, self.P = g, c1, grid.n_cells
        self.influx = np.array([isinstance(z, InfluxZone) for z in self.zones], dtype=bool)
        self.threshold = np.array([z.p_res if isinstance(z, InfluxZone) else z.p_frac for z in self.zones])
        self.index = np.array([z.pi if isinstance(z, InfluxZone) else z.ii for z in self.zones])
        self.t_open = np.array([z.t_open for z in self.zones])
        self.rho_x = next((z.rho for z in self.zones if isinstance(z, InfluxZone)), 0.0)
        self.kappa = 0.0
        if self.influx.any():
            k = int(np.argmax(self.influx))
            rho_m = float(rho_mud_zone(self.threshold[k], self.zones[k].depth))
            if self.rho_x > rho_m:
                raise ValueError(f"zones[{k}].rho = {self.rho_x:g} kg/m^3 is heavier than the mud there "
                                 f"({rho_m:.1f} kg/m^3); allowed range [500, {rho_m:.1f}] kg/m^3")
            self.kappa = (rho_m - self.rho_x) / self.rho_x

    def __bool__(self):
        return bool(self.zones)

    def set_gradient(self, p):
        """Take the pressure gradient at each zone from the cell pressures ``p`` (Pa/m; at the start of a step)."""
        self.grad = (p[self.cell] - p[self.other]) / self.dz_other

    def rates(self, p, rho, t):
        """Volume rates of the zones at cell pressures ``p`` and mixture densities ``rho`` at time ``t``.

        Returns
        -------
        q : ndarray (n_zones,)
            ``q_x`` of an influx zone, ``q_l`` of a loss zone (m^3/s, >= 0).
        dq : ndarray (n_zones,)
            ``d q / d p_k`` of each zone's cell (m^3/s per Pa; ``-PI`` or ``II`` times ``d p_z / d p_k`` while it
            flows, else 0).
        """
        k = self.cell
        p_z = p[k] + self.grad * self.dz
        gap = np.where(self.influx, self.threshold - p_z, p_z - self.threshold)
        open_ = (t >= self.t_open) & (gap > 0.0)
        q = np.where(open_, self.index * gap, 0.0)
        dq = np.where(open_, np.where(self.influx, -self.index, self.index), 0.0)
        return q, dq

    def sources(self, p, rho, X, t):
        """Per-cell mass sources of the mixture and of the influx tracer, and their slopes in ``p_k``.

        ``X`` holds the cells' influx mass fractions (the loss takes the influx with the mud).

        Returns
        -------
        s, s_x, ds, ds_x : ndarray (P,)
            Mass source (kg/s; influx positive, loss negative), tracer source, and their derivatives
            with respect to the cell's own pressure (kg/s per Pa); the slope of the loss's density is kept.
        q : ndarray (n_zones,)
            The zones' volume rates (:meth:`rates`).
        """
        q, dq = self.rates(p, rho, t)
        k = self.cell
        rho_k, X_k, r = rho[k], X[k], self.rho_x
        m_rate = np.where(self.influx, r * q, -rho_k * q)
        x_rate = np.where(self.influx, r * q, -X_k * rho_k * q)
        dm = np.where(self.influx, r * dq, -(rho_k * dq + self.c1 * q))
        dx = np.where(self.influx, r * dq, -X_k * (rho_k * dq + self.c1 * q))
        P = self.P
        return (np.bincount(k, m_rate, P), np.bincount(k, x_rate, P), np.bincount(k, dm, P),
                np.bincount(k, dx, P), q)


_EDGE_KEYS = {"influx": {"depth_m", "p_res_bar", "pi_lpm_per_bar", "rho_kgm3", "t_open_s"},
              "loss": {"depth_m", "p_frac_bar", "ii_lpm_per_bar", "t_open_s"}}


def zones_from_edge(influx=None, loss=None):
    """Zones from a well file's ``influx_zones`` and ``loss_zones`` (lists of mappings in edge units).

    An influx zone: ``depth_m``, ``p_res_bar``, ``pi_lpm_per_bar`` and optionally ``rho_kgm3``
    (default 1030) and ``t_open_s`` (default 0). A loss zone: ``depth_m``, ``p_frac_bar``,
    ``ii_lpm_per_bar`` and optionally ``t_open_s``.
    """
    from mpdlib import units
    out = []
    for kind, items in (("influx", influx), ("loss", loss)):
        if items is None:
            continue
        if not isinstance(items, (list, tuple)):
            raise ValueError(f"{kind}_zones = {items!r} is not a list of zones (mappings)")
        for i, item in enumerate(items):
            name = f"{kind}_zones[{i}]"
            if not isinstance(item, dict):
                raise ValueError(f"{name} = {item!r} is not a mapping")
            unknown = set(item) - _EDGE_KEYS[kind]
            required = {"depth_m", "p_res_bar", "pi_lpm_per_bar"} if kind == "influx" else \
                {"depth_m", "p_frac_bar", "ii_lpm_per_bar"}
            if unknown or not required <= set(item):
                raise ValueError(f"{name} has keys {sorted(item)}; allowed keys {sorted(_EDGE_KEYS[kind])}, "
                                 f"required {sorted(required)}")
            try:
                vals = {k: float(v) for k, v in item.items()}
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {item!r}: every value must be a number") from None
            t_open = vals.get("t_open_s", 0.0)
            if kind == "influx":
                out.append(InfluxZone(vals["depth_m"], units.bar_to_pa(vals["p_res_bar"]),
                                      units.lpm_to_m3s(vals["pi_lpm_per_bar"]) / 1e5, vals.get("rho_kgm3", 1030.0),
                                      t_open))
            else:
                out.append(LossZone(vals["depth_m"], units.bar_to_pa(vals["p_frac_bar"]),
                                    units.lpm_to_m3s(vals["ii_lpm_per_bar"]) / 1e5, t_open))
    return check_zones(out)
