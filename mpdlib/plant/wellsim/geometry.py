"""Validated geometry of the vertical dual-gradient well (SI, depths below the rig).

Thesis numbers (table 7.1): extraction pump at ``pump_depth`` = h_r = 2150 m,
well depth ``total_depth`` = d = 9220 m, riser annulus area 0.652 m^2. The
rest is not given by the thesis and is our choice, typical of a deep-water
well drilled with a large hole (which keeps the annulus friction as low as
the thesis's F_a):

* 13 3/8" casing, ID 0.3153 m, from the wellhead (at the pump depth) to the
  shoe at 5500 m; 12 1/4" open hole (0.3112 m) below;
* 5 1/2" drill pipe, OD 0.1397 m, ID 0.1214 m;
* bottom-hole assembly of 8" drill collars, OD 0.2032 m, ID 0.0714 m, 200 m;
* bit with three 16/32" nozzles, total flow area 3.8e-4 m^2, C_d = 0.95.
"""

from dataclasses import dataclass, fields, replace

import numpy as np

from mpdlib.validate import check_positive, check_real, reject_unknown


@dataclass(frozen=True)
class WellGeometry:
    """Vertical well, drill string and riser.

    Attributes
    ----------
    pump_depth : float
        Depth of the subsea extraction pump, h_r (m). The riser above it has
        the annulus area ``riser_area``; the well below it is cased to
        ``casing_shoe_depth`` then open hole to ``total_depth``.
    total_depth : float
        Well (bit) depth, d (m).
    riser_area : float
        Riser annulus area, riser minus drill string, A (m^2).
    casing_id : float
        Casing inner diameter (m).
    casing_shoe_depth : float
        Casing shoe depth (m), in (pump_depth, total_depth].
    hole_diameter : float
        Open-hole diameter (m).
    pipe_od, pipe_id : float
        Drill-pipe outer and inner diameter (m).
    bha_length : float
        Bottom-hole assembly length above the bit (m), in [0, total_depth - pump_depth).
    bha_od, bha_id : float
        Bottom-hole assembly outer and inner diameter (m).
    nozzle_area : float
        Total flow area of the bit nozzles (m^2).
    nozzle_cd : float
        Nozzle discharge coefficient, in (0, 1].
    """

    pump_depth: float = 2150.0
    total_depth: float = 9220.0
    riser_area: float = 0.652
    casing_id: float = 0.3153
    casing_shoe_depth: float = 5500.0
    hole_diameter: float = 0.3112
    pipe_od: float = 0.1397
    pipe_id: float = 0.1214
    bha_length: float = 200.0
    bha_od: float = 0.2032
    bha_id: float = 0.0714
    nozzle_area: float = 3.8e-4
    nozzle_cd: float = 0.95

    def __post_init__(self):
        check_positive("pump_depth", self.pump_depth, "m")
        check_positive("total_depth", self.total_depth, "m")
        check_real("pump_depth", self.pump_depth, lo=0.0, hi=self.total_depth, lo_open=True,
                   hi_open=True, unit="m (must lie inside (0, total_depth))")
        check_positive("riser_area", self.riser_area, "m^2")
        check_positive("casing_id", self.casing_id, "m")
        check_positive("hole_diameter", self.hole_diameter, "m")
        check_real("casing_shoe_depth", self.casing_shoe_depth, lo=self.pump_depth, hi=self.total_depth,
                   lo_open=True, unit="m (must lie inside (pump_depth, total_depth])")
        check_positive("pipe_od", self.pipe_od, "m")
        check_real("pipe_id", self.pipe_id, lo=0.0, hi=self.pipe_od, lo_open=True, hi_open=True,
                   unit="m (must lie inside (0, pipe_od))")
        check_real("pipe_od", self.pipe_od, lo=0.0, hi=min(self.casing_id, self.hole_diameter),
                   lo_open=True, hi_open=True, unit="m (must be smaller than casing_id and hole_diameter)")
        check_real("bha_length", self.bha_length, lo=0.0, hi=self.total_depth - self.pump_depth,
                   hi_open=True, unit="m (must lie inside [0, total_depth - pump_depth))")
        check_positive("bha_od", self.bha_od, "m")
        check_real("bha_id", self.bha_id, lo=0.0, hi=self.bha_od, lo_open=True, hi_open=True,
                   unit="m (must lie inside (0, bha_od))")
        outer_at_bha = self.hole_diameter if self.total_depth - self.bha_length >= self.casing_shoe_depth \
            else min(self.hole_diameter, self.casing_id)
        check_real("bha_od", self.bha_od, lo=0.0, hi=outer_at_bha, lo_open=True, hi_open=True,
                   unit="m (must be smaller than the hole around it)")
        check_positive("nozzle_area", self.nozzle_area, "m^2")
        check_real("nozzle_cd", self.nozzle_cd, lo=0.0, hi=1.0, lo_open=True, unit="")

    @property
    def bha_top(self):
        """Depth of the top of the bottom-hole assembly (m)."""
        return self.total_depth - self.bha_length

    def string_sections(self):
        """Drill-string flow sections top-down: list of (z_top, z_bot, area, D_h)."""
        out = []
        for z1, z2, d_in in ((0.0, self.bha_top, self.pipe_id), (self.bha_top, self.total_depth, self.bha_id)):
            if z2 > z1:
                out.append((z1, z2, np.pi / 4.0 * d_in ** 2, d_in))
        return out

    def annulus_sections(self):
        """Well-annulus flow sections below the pump, top-down: list of (z_top, z_bot, area, D_h).

        Outer wall: casing above the shoe, open hole below. Inner wall: drill
        pipe above the BHA top, BHA below. ``D_h = D_outer - D_inner``.
        """
        cuts = sorted({self.pump_depth, self.casing_shoe_depth, self.bha_top, self.total_depth})
        cuts = [c for c in cuts if self.pump_depth <= c <= self.total_depth]
        out = []
        for z1, z2 in zip(cuts[:-1], cuts[1:]):
            if z2 <= z1:
                continue
            zm = 0.5 * (z1 + z2)
            d_o = self.casing_id if zm < self.casing_shoe_depth else self.hole_diameter
            d_i = self.bha_od if zm > self.bha_top else self.pipe_od
            out.append((z1, z2, np.pi / 4.0 * (d_o ** 2 - d_i ** 2), d_o - d_i))
        return out

    def with_(self, **kw):
        """Copy with fields replaced (validated again); unknown names are refused."""
        reject_unknown("geometry field", kw, {f.name for f in fields(self)})
        return replace(self, **kw)
