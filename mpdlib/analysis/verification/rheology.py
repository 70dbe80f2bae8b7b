"""The API RP 13D friction of the well against exact laminar solutions and turbulent laws.

Laminar references (SI throughout):

* Hagen–Poiseuille, ``dp/dL = 128 mu q / (pi D^4)``, for a Newtonian pipe;
* the Rabinowitsch–Mooney integral for Herschel–Bulkley pipe flow in closed form,
  :func:`hb_exact_shear_rate` (power law for ``tau_y = 0``, Buckingham–Reiner for
  ``n = 1``), inverted for the wall stress by :func:`hb_exact_wall_stress`;
* the exact Newtonian concentric annulus, :func:`concentric_annulus_flow`.

Turbulent references for a Newtonian fluid: Blasius (:func:`blasius_fanning`) and the
smooth-pipe Colebrook law (:func:`colebrook_fanning`), both as Fanning factors.

:func:`laminar_checks` and :func:`turbulent_checks` evaluate
:mod:`mpdlib.plant.wellsim.rheology` against them and return the errors as plain data.
"""

import numpy as np
from scipy.optimize import brentq

from mpdlib.plant.wellsim import rheology as rh
from mpdlib.validate import check_positive, check_real


def hb_exact_shear_rate(tau_w, tau_y, K, n):
    """Exact laminar Herschel–Bulkley pipe flow: ``8V/D`` (1/s) at the wall stress ``tau_w``.

    Parameters
    ----------
    tau_w : float
        Wall shear stress (Pa), above ``tau_y``.
    tau_y, K, n : float
        Yield stress (Pa), consistency (Pa s^n) and flow index.

    Returns
    -------
    float
        ``8V/D = 4/tau_w^3 int_{tau_y}^{tau_w} tau^2 ((tau - tau_y)/K)^(1/n) dtau``
        (Rabinowitsch–Mooney) in closed form with ``X = tau_w - tau_y``:
        ``4 n X^((1+n)/n) / (K^(1/n) tau_w^3) [X^2/(1+3n) + 2 tau_y X/(1+2n) + tau_y^2/(1+n)]``.
    """
    X = tau_w - tau_y
    return (4.0 * n * X ** ((1 + n) / n) / (K ** (1 / n) * tau_w ** 3)
            * (X * X / (1 + 3 * n) + 2 * tau_y * X / (1 + 2 * n) + tau_y ** 2 / (1 + n)))


def hb_exact_wall_stress(V, D, tau_y, K, n):
    """Exact laminar wall stress (Pa) of Herschel–Bulkley flow at mean speed ``V`` in a pipe of diameter ``D``.

    :func:`hb_exact_shear_rate` inverted with :func:`scipy.optimize.brentq` on
    ``(tau_y, 1e5]`` Pa at relative tolerance 1e-14.

    Raises
    ------
    ValueError
        If ``V`` or ``D`` is not strictly positive.
    """
    check_positive("V", V, "m/s")
    check_positive("D", D, "m")
    g8 = 8 * V / D
    return brentq(lambda t: hb_exact_shear_rate(t, tau_y, K, n) - g8, tau_y * (1 + 1e-12) + 1e-12, 1e5,
                  xtol=1e-14, rtol=1e-14)


def api_wall_stress(V, D, tau_y, K, n, delta=0):
    """Wall stress (Pa) of the API RP 13D method at mean speed ``V``; ``delta`` 0 pipe, 1 annulus (slot)."""
    return rh.wall_shear_stress(rh.wall_shear_rate(V, D, rh.geometry_factor(n, delta)), tau_y, K, n, delta)


def concentric_annulus_flow(G, mu, r_outer, r_inner):
    """Exact laminar Newtonian flow rate (m^3/s) of a concentric annulus under the gradient ``G`` (Pa/m).

    ``Q = pi G / (8 mu) [Ro^4 - Ri^4 - (Ro^2 - Ri^2)^2 / ln(Ro/Ri)]``.

    Raises
    ------
    ValueError
        If the radii are not ``0 < r_inner < r_outer``.
    """
    check_positive("r_inner", r_inner, "m")
    check_real("r_outer", r_outer, lo=r_inner, lo_open=True, unit="m (above r_inner)")
    Ro, Ri = r_outer, r_inner
    return np.pi * G / (8 * mu) * (Ro ** 4 - Ri ** 4 - (Ro ** 2 - Ri ** 2) ** 2 / np.log(Ro / Ri))


def blasius_fanning(Re):
    """Blasius smooth-pipe Fanning factor ``0.0791 Re^(-1/4)`` (valid for Re about 4e3–1e5)."""
    return 0.0791 * np.asarray(Re, dtype=float) ** -0.25


def colebrook_fanning(Re):
    """Smooth-pipe Colebrook Fanning factor: ``1/sqrt(f_D) = -2 log10(2.51/(Re sqrt(f_D)))``, ``f = f_D/4``.

    Raises
    ------
    ValueError
        If ``Re`` is below 2000 (the law is turbulent).
    """
    Re = check_real("Re", Re, lo=2000.0, unit="(turbulent Reynolds number)")
    fd = brentq(lambda f: 1 / np.sqrt(f) + 2 * np.log10(2.51 / (Re * np.sqrt(f))), 1e-4, 1.0)
    return fd / 4.0


def _row(case, range_text, err):
    return {"case": case, "range": range_text, "max_rel_err": err}


def laminar_checks(muds, geometry):
    """The laminar friction of :mod:`~mpdlib.plant.wellsim.rheology` against exact solutions.

    Parameters
    ----------
    muds : dict
        ``{system: Mud}``; each mud is checked in the drill pipe of ``geometry``.
    geometry : WellGeometry
        Gives the drill-pipe diameters and the casing ID (the annulus diameter ratio).

    Returns
    -------
    dict
        ``rows``: list of ``{"case", "range", "max_rel_err"}`` in the order of the
        chapter's table; ``hagen_poiseuille``, ``creeping``, ``power_law``,
        ``bingham``, ``bingham_minus_xi4_over_3``, ``annulus_slot`` (max relative
        errors); ``hb`` with ``{system: {"max", "max_xi_055"}}`` (all speeds, and where
        ``tau_y/tau_w <= 0.55``) for the API form; ``exact_law`` ``{system: max}`` for the
        simulator's tabulated exact law; ``bingham_xi`` and ``bingham_err`` (arrays);
        ``metrics`` (the chapter's metric names).
    """
    if not isinstance(muds, dict) or not muds:
        raise ValueError(f"muds = {muds!r} must be a non-empty dict {{system: Mud}}")
    rows = []
    # 1. Newtonian pipe vs Hagen–Poiseuille, and its creeping limit
    mu, D, rho = 0.05, 0.1, 1000.0
    A = np.pi * D ** 2 / 4
    q = np.linspace(1e-5, 3.5e-3, 40)
    Re_hp = rho * q / A * D / mu
    hp_err = np.max(np.abs(rh.pressure_gradient(q / A, rho, D, 0, 0.0, mu, 1.0)
                           / (128 * mu * q / (np.pi * D ** 4)) - 1))
    creep_err = abs(rh.pressure_gradient(1e-4, rho, D, 0, 0.0, mu, 1.0) / (32 * mu * 1e-4 / D ** 2) - 1)
    rows.append(_row("Newtonian pipe vs Hagen–Poiseuille", f"Re {Re_hp.min():.2g}–{Re_hp.max():.3g}", hp_err))
    rows.append(_row("Newtonian pipe, creeping flow (V = 1e-4 m/s)", "Re ≪ 1", creep_err))
    # 2. power-law pipe (tau_y = 0): the method is exact
    pl_err = max(abs(api_wall_stress(V, 0.12, 0.0, 0.8, 0.6) / hb_exact_wall_stress(V, 0.12, 0.0, 0.8, 0.6) - 1)
                 for V in (1e-3, 0.05, 0.7, 2.0))
    rows.append(_row("power-law pipe (τ_y = 0, n = 0.6) vs exact", "V 0.001–2 m/s", pl_err))
    # 3. Bingham pipe vs Buckingham–Reiner: the API form misses the xi^4/3 term exactly
    ty_b, mu_b, D_b = 6.0, 0.03, 0.1
    bing = []
    for V in np.geomspace(1e-3, 5.0, 12):
        te = hb_exact_wall_stress(V, D_b, ty_b, mu_b, 1.0)
        bing.append((ty_b / te, api_wall_stress(V, D_b, ty_b, mu_b, 1.0) / te - 1))
    bing = np.array(bing)
    bing_dev = np.max(np.abs(bing[:, 1] - bing[:, 0] ** 4 / 3))
    bing_max = float(np.max(np.abs(bing[:, 1])))
    rows.append(_row("Bingham pipe vs Buckingham–Reiner",
                     f"τ_y/τ_w {bing[:, 0].min():.2g}–{bing[:, 0].max():.2g}", bing_max))
    rows.append(_row("… error minus ξ⁴/3 (the term the API form drops)", "same", bing_dev))
    # 4. each mud in the drill pipe, laminar wall stress vs the exact HB law
    hb = {}
    V_all = np.geomspace(0.01, 3.0, 24)
    for s, m in muds.items():
        errs, xis = [], []
        for V in V_all:
            te = hb_exact_wall_stress(V, geometry.pipe_id, m.tau_y, m.K, m.n)
            errs.append(abs(api_wall_stress(V, geometry.pipe_id, m.tau_y, m.K, m.n) / te - 1))
            xis.append(m.tau_y / te)
        errs, xis = np.array(errs), np.array(xis)
        hb[s] = {"max": float(errs.max()), "max_xi_055": float(errs[xis <= 0.55].max())}
        rows.append(_row(f"{s.upper()} mud in the drill pipe vs exact HB",
                         f"V 0.01–3 m/s, τ_y/τ_w {xis.min():.2f}–{xis.max():.2f}", hb[s]["max"]))
        rows.append(_row("… where τ_y/τ_w ≤ 0.55", f"V {V_all[xis <= 0.55].min():.2g}–3 m/s", hb[s]["max_xi_055"]))
    # 4b. the simulator's laminar law (the tabulated exact solution) against the root-found exact law
    sim_err = {}
    for s, m in muds.items():
        law = rh.ExactLaminar(m.n, 0)
        errs = []
        for V in V_all:
            te = hb_exact_wall_stress(V, geometry.pipe_id, m.tau_y, m.K, m.n)
            tN = m.K * rh.wall_shear_rate(V, geometry.pipe_id, rh.geometry_factor(m.n, 0)) ** m.n
            errs.append(abs(float(law.wall_stress(tN, m.tau_y)) / te - 1))
        sim_err[s] = float(max(errs))
        rows.append(_row(f"{s.upper()} mud, the simulator's laminar law vs exact HB", "V 0.01–3 m/s", sim_err[s]))
    # 5. Newtonian annulus (slot approximation) vs the exact concentric annulus at the well's ratio
    kappa = geometry.pipe_od / geometry.casing_id
    Ro, Ri, Gp = 0.5 * geometry.casing_id, 0.5 * geometry.pipe_od, 1.0
    Va = concentric_annulus_flow(Gp, mu, Ro, Ri) / (np.pi * (Ro ** 2 - Ri ** 2))
    ann_err = abs(rh.pressure_gradient(Va, 1.0, 2 * (Ro - Ri), 1, 0.0, mu, 1.0) / Gp - 1)
    rows.append(_row("Newtonian annulus vs exact concentric annulus", f"D_i/D_o = {kappa:.3f}", ann_err))
    metrics = dict(hagen_poiseuille_max_rel_err=float(hp_err), power_law_max_rel_err=float(pl_err),
                   bingham_max_rel_err=bing_max, bingham_err_minus_xi4_over_3=float(bing_dev))
    metrics.update({f"hb_{s}_pipe_max_rel_err": hb[s]["max"] for s in muds})
    metrics["annulus_slot_rel_err"] = float(ann_err)
    metrics.update({f"exact_law_{s}_pipe_max_rel_err": v for s, v in sim_err.items()})
    return {"rows": rows, "hagen_poiseuille": float(hp_err), "creeping": float(creep_err),
            "power_law": float(pl_err), "bingham": bing_max, "bingham_minus_xi4_over_3": float(bing_dev),
            "bingham_xi": bing[:, 0], "bingham_err": bing[:, 1], "hb": hb, "annulus_slot": float(ann_err),
            "diameter_ratio": float(kappa), "exact_law": sim_err, "metrics": metrics}


def turbulent_checks(Re=None):
    """The Newtonian (n = 1) API friction factor against Blasius and smooth-pipe Colebrook.

    Parameters
    ----------
    Re : array_like, optional
        Reynolds numbers, default 200 points log-spaced over 4e3–1e5 (Blasius's range).

    Returns
    -------
    dict
        ``Re``, ``f_api``, ``f_blasius``, ``f_colebrook`` (arrays, Fanning),
        ``blasius_max_rel_err``, ``colebrook_max_rel_err`` and ``metrics``.
    """
    Re = np.geomspace(4e3, 1e5, 200) if Re is None else np.asarray(Re, dtype=float)
    f_api = rh.friction_factor(Re, 1.0)
    f_blasius = blasius_fanning(Re)
    f_cole = np.array([colebrook_fanning(r) for r in Re])
    blasius_err = float(np.max(np.abs(f_api / f_blasius - 1)))
    cole_err = float(np.max(np.abs(f_api / f_cole - 1)))
    return {"Re": Re, "f_api": f_api, "f_blasius": f_blasius, "f_colebrook": f_cole,
            "blasius_max_rel_err": blasius_err, "colebrook_max_rel_err": cole_err,
            "metrics": dict(turbulent_vs_blasius_max_rel_err=blasius_err, turbulent_vs_colebrook_max_rel_err=cole_err)}
