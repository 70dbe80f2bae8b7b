"""Staggered finite-volume grid along the flow path: drill string down, annulus up.

The path coordinate ``s`` runs from the top of the drill string (``s = 0``,
the rig) down to the bit (``s = d``) and up the well annulus to the
extraction pump (``s = 2 d - h_r``); depth is ``z = s`` in the string and
``z = 2 d - s`` in the annulus. The string is cut into ``n_string`` equal
control volumes and the annulus into ``n_annulus``; pressures live at the
cell centres, mass flows on the faces between them (Kaasa et al. 2012 style
lumped hydraulics, staggered as usual for compressible pipe flow).

Face ``f`` joins cell ``f`` to cell ``f + 1``; the last face joins the top
annulus cell to the riser bottom (the extraction-pump inlet, at ``z = h_r``).
The face between the last string cell and the first annulus cell is the bit.
Each face carries

* inertia ``I_f = sum L/A`` over the path between the two centres (1/m);
* ``a_f``, ``b_f``: the signed depth changes over the upstream and the
  downstream half (the hydrostatic half-cell integrals of
  :mod:`mpdlib.plant.wellsim.hydraulics` are built on them);
* friction segments: pieces of the path with uniform flow area and hydraulic
  diameter, each evaluated with the density of the half-cell it lies in.

Cell volumes are exact integrals of the flow area over the cell.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib.validate import check_int


@dataclass(frozen=True)
class Grid:
    """Arrays describing the discretised flow path (see module docstring)."""

    n_string: int
    n_annulus: int
    s_edges: np.ndarray
    z_cell: np.ndarray
    volume: np.ndarray
    inertia: np.ndarray
    grav_up: np.ndarray
    grav_dn: np.ndarray
    seg_face: np.ndarray
    seg_node: np.ndarray
    seg_L: np.ndarray
    seg_A: np.ndarray
    seg_Dh: np.ndarray
    seg_alpha: np.ndarray
    half_top: tuple
    half_bit_string: tuple
    half_bit_annulus: tuple

    @property
    def n_cells(self):
        """Number of control volumes (string + annulus)."""
        return self.n_string + self.n_annulus

    @property
    def bit_face(self):
        """Index of the bit face."""
        return self.n_string - 1


def split_cells(n_cells, d, h_r):
    """Split ``n_cells`` between string (length d) and annulus (length d - h_r) by length, >= 2 each."""
    check_int("n_cells", n_cells, lo=4, hi=100000)
    ns = int(round(n_cells * d / (2.0 * d - h_r)))
    ns = min(max(ns, 2), n_cells - 2)
    return ns, n_cells - ns


def _path_sections(geom):
    d = geom.total_depth
    out = [(z1, z2, A, Dh, 0.0) for (z1, z2, A, Dh) in geom.string_sections()]
    for z1, z2, A, Dh in reversed(geom.annulus_sections()):
        out.append((2.0 * d - z2, 2.0 * d - z1, A, Dh, 1.0))
    return out


def _pieces(sections, s1, s2):
    """Pieces (length, A, D_h, alpha) of the path between s1 < s2."""
    out = []
    for a, b, A, Dh, al in sections:
        lo, hi = max(a, s1), min(b, s2)
        if hi > lo:
            out.append((hi - lo, A, Dh, al))
    return out


def _half(sections, s1, s2):
    """Arrays (L, A, D_h, alpha) of a half cell, for the end-point reconstructions."""
    p = _pieces(sections, min(s1, s2), max(s1, s2))
    return tuple(np.array([x[i] for x in p]) for i in range(4))


def build_grid(geom, n_string, n_annulus):
    """Build the :class:`Grid` for ``geom`` with the given numbers of volumes."""
    check_int("n_string", n_string, lo=2)
    check_int("n_annulus", n_annulus, lo=2)
    d, h_r = geom.total_depth, geom.pump_depth
    s_end = 2.0 * d - h_r
    sections = _path_sections(geom)

    def depth(s):
        return np.where(np.asarray(s) <= d, s, 2.0 * d - np.asarray(s))

    edges = np.concatenate([np.linspace(0.0, d, n_string + 1), np.linspace(d, s_end, n_annulus + 1)[1:]])
    s_c = 0.5 * (edges[:-1] + edges[1:])
    P = n_string + n_annulus
    z_c = depth(s_c)
    vol = np.array([sum(L * A for L, A, _, _ in _pieces(sections, edges[k], edges[k + 1])) for k in range(P)])

    inertia = np.zeros(P)
    a = np.zeros(P)
    b = np.zeros(P)
    segs = []  # (face, node, L, A, Dh, alpha)
    for f in range(P):
        s_face = edges[f + 1]
        up = _pieces(sections, s_c[f], s_face)
        segs += [(f, f, L, A, Dh, al) for (L, A, Dh, al) in up]
        a[f] = depth(s_face) - z_c[f]
        if f < P - 1:
            dn = _pieces(sections, s_face, s_c[f + 1])
            segs += [(f, f + 1, L, A, Dh, al) for (L, A, Dh, al) in dn]
            b[f] = z_c[f + 1] - depth(s_face)
        else:
            dn = []
        inertia[f] = sum(L / A for L, A, _, _ in up + dn)
    seg = np.array(segs)
    return Grid(
        n_string=n_string, n_annulus=n_annulus, s_edges=edges, z_cell=z_c, volume=vol,
        inertia=inertia, grav_up=a, grav_dn=b,
        seg_face=seg[:, 0].astype(int), seg_node=seg[:, 1].astype(int), seg_L=seg[:, 2],
        seg_A=seg[:, 3], seg_Dh=seg[:, 4], seg_alpha=seg[:, 5],
        half_top=_half(sections, 0.0, s_c[0]),
        half_bit_string=_half(sections, s_c[n_string - 1], d),
        half_bit_annulus=_half(sections, d, s_c[n_string]),
    )
