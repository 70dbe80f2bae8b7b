"""The transient well simulator: state, pumps, time stepping and outputs.

:class:`WellSimulator` integrates the compressible hydraulics of
:mod:`mpdlib.plant.wellsim.hydraulics` with implicit (backward) Euler, ``substeps`` steps
per call of :meth:`WellSimulator.step` (zero-order-hold pump commands). The
state is conservative: cell masses ``m_k``, face mass flows ``w_f`` and the
riser mud mass ``M``. After each Newton solve the masses are advanced with
exactly the face fluxes of the solution,

    m_k <- m_k + dt (w_{k-1} - w_k),   M <- M + dt (w_last + w_fill - w_out),

so the total mud mass changes by exactly ``dt (w_in + w_fill - w_out)`` per
step (to round-off); pressures and the level are then recovered from the
masses. The cumulative pumped masses are reported as ``mass_in_total`` and
``mass_out_total``.

Outputs (SI; see :meth:`WellSimulator.outputs`): ``t``, ``p_out`` (extraction
pump inlet), ``bhp`` (at the bit depth), ``p_standpipe`` (string top),
``h`` (riser level above the pump), ``q_bit`` (volumetric flow through the
nozzles at local conditions), ``mud_mass`` (total in string, annulus and
riser), ``rho_a`` (mud mass in annulus and riser divided by their mud
volume -- the quantity the EKF's rho_a stands for), the applied pump rates
``q_in``, ``q_out``, ``q_fill`` with saturation flags ``sat_in``, ``sat_out``,
``sat_fill``. Extra keys include ``rho_riser`` (``M/(A h)``, so that
``p_out = p_top + g rho_riser h`` exactly, eq. 3.3/3.6 in mean form),
``rho_a_hyd`` (depth-weighted mean density of annulus and riser, the density
that makes the static BHP of eq. 3.4/3.7 exact), ``w_bit`` (kg/s),
``mass_in_total`` and ``mass_out_total`` (kg since the last reset), the
rate-limit flags ``rate_limited_*``, ``p_bit_string`` (inside the string above
the nozzles) and ``newton_iterations``.

Behaviour after the main pump stops (:mod:`mpdlib.plant.wellsim.stringend`). With a
drill-string valve the string holds its U-tube imbalance and the standpipe stays at or
above the rig pressure; without one the string U-tubes: mud falls into the annulus,
the riser level rises, and the string drains below the rig (``string_drained_m``) with
vacuum or air above it, until the columns balance; the pump refills it on restart.
No pressure falls below the gas pressure above the drained string (at least the
vapour pressure). Each face sticks at zero flow while the pressure difference across
it is within the mud's yield capacity ``4 tau_y L/D_h``, so the friction pressure
trapped in the annulus after a stop stays, and never exceeds that capacity; no
smoothing width decides it. Extra keys: ``string_drained_m``, ``dsv_open``,
``n_stuck`` (faces at rest).

Influx and loss (:mod:`mpdlib.plant.wellsim.zones`, ``WellSimConfig.zones``): the zones add their
mass to the cell balances, so the total changes by ``dt (w_in + w_fill - w_out + w_influx -
w_loss)`` per step, to round-off. Extra keys: ``q_influx``, ``q_loss`` (m^3/s at the zones),
``influx_volume``, ``loss_volume`` (m^3), ``mass_influx_total``, ``mass_loss_total`` (kg), and the
influx held in the annulus and in the riser (``influx_annulus_kg``, ``influx_riser_kg``).

Other limitations: single-phase mud everywhere; static temperature field;
rheology independent of pressure (and of temperature unless the mud's coefficients say
otherwise, ``Mud.rheology``); riser column static (no friction); the drained
length of the string is a virtual column (see :mod:`mpdlib.plant.wellsim.hydraulics`).
"""

import numpy as np

from mpdlib.plant.design import WellLevelError as _DesignWellLevelError
from mpdlib.validate import check_positive, check_real
from mpdlib.plant.wellsim.config import THESIS_LEVEL, WellSimConfig, check_system
from mpdlib.plant.wellsim.fluid import Mud, get_mud
from mpdlib.plant.wellsim.grid import build_grid, split_cells
from mpdlib.plant.wellsim.hydraulics import Hydraulics
from mpdlib.plant.wellsim.pumps import Pump
from mpdlib.plant.wellsim.riser import RiserColumn
from mpdlib.plant.wellsim.stringend import CRACK_STEP


class WellLevelError(_DesignWellLevelError):
    """The riser mud level reached the rig (``h >= h_r``) or the extraction pump (``h <= 0``)."""


class WellSimulator:
    """High-fidelity transient dual-gradient well (AGR or ORS).

    Parameters
    ----------
    system : {"agr", "ors"}
    mud : Mud or str, optional
        Mud set or its name; default the calibrated mud of the system.
    config : WellSimConfig, optional
        Geometry, temperature, pumps and constants; default :class:`WellSimConfig()`.
    n_cells : int
        Number of control volumes along string and annulus together (split by
        length, e.g. 100 -> 57 string + 43 annulus).
    h0 : float, optional
        Initial riser level (m above the pump); default the thesis level
        (2120 m AGR, 2020 m ORS).

    Notes
    -----
    Call :meth:`steady_state` (or :meth:`reset`) before :meth:`step`; the
    constructor already starts at rest (zero flows) at ``h0``.
    """

    def __init__(self, system="agr", mud=None, config=None, n_cells=100, h0=None):
        self.system = check_system(system)
        if mud is None:
            mud = get_mud(system)
        elif isinstance(mud, str):
            mud = get_mud(mud)
        if not isinstance(mud, Mud):
            raise ValueError(f"mud = {mud!r} is not a Mud or a mud name ('agr', 'ors')")
        self.mud = mud
        self.config = WellSimConfig() if config is None else config
        if not isinstance(self.config, WellSimConfig):
            raise ValueError(f"config = {self.config!r} is not a WellSimConfig")
        c, geo = self.config, self.config.geometry
        self.h_r, self.d, self.A = geo.pump_depth, geo.total_depth, geo.riser_area
        ns, na = split_cells(n_cells, self.d, self.h_r)
        self.grid = build_grid(geo, ns, na)
        self.riser = RiserColumn(system, mud, c.temperature, geo.riser_area, geo.pump_depth,
                                 c.p0, c.rho_w, c.g)
        self.hyd = Hydraulics(self.grid, mud, c.temperature, self.riser, geo, c.g, c.q_eps,
                              string=c.string, law=c.laminar, zones=c.zones)
        self.rho_pit = float(mud.density(c.p0, c.temperature.t_surface))
        self.pumps = {"in": Pump("q_in", c.main_pump), "out": Pump("q_out", c.extraction_pump),
                      "fill": Pump("q_fill", c.fill_pump)}
        if self.hyd.dsv and c.string.dsv_crack is None:
            self.hyd.crack = self._auto_crack(h0)
        self.steady_state(0.0, 0.0, 0.0, h=h0)

    def _auto_crack(self, h0):
        """Cracking pressure that holds the string full at rest at ``h0`` with the standpipe at ``p0``.

        The U-tube imbalance at rest, ``p0 - p_top``, with ``p_top`` the string-top pressure of
        a full string hanging from the annulus through an open bit, rounded up to the next
        5 bar (at least 5 bar).
        """
        h = THESIS_LEVEL[self.system] if h0 is None else h0
        h = check_real("h", h, lo=0.0, hi=self.h_r, lo_open=True, hi_open=True,
                       unit="m (mud level above the pump must lie inside (0, h_r))")
        _, p_out, _, _ = self.riser.state(h)
        w0 = np.zeros(self.grid.n_cells)
        crack = 0.0
        for _ in range(100):        # the string is compressed by the pressure it holds: check and step up
            self.hyd.crack = crack
            p = self.hyd.steady_pressures(w0, p_out)
            imbalance = self.config.p0 - (self.hyd.p_gas + self.hyd.steady_top(p, 0.0))
            if crack > 0.0 and imbalance <= 0.0:
                return crack
            crack = max(crack + CRACK_STEP, CRACK_STEP * np.ceil(imbalance / CRACK_STEP))
        raise ValueError(f"dsv_crack = None: no cracking pressure up to {crack / 1e5:g} bar holds the string full at "
                         f"rest at h = {h:g} m; give dsv_crack (a well file's dsv_crack_bar), allowed range "
                         f"[0, 1000] bar")

    # ---- state ----------------------------------------------------------------------
    def _check_level(self, h, t):
        if not 0.0 < h < self.h_r:
            where = "reached the rig (top of the riser)" if h >= self.h_r else "fell to the extraction pump"
            raise WellLevelError(f"mud level h = {h:.3f} m at t = {t:g} s {where}; allowed range "
                                 f"(0, {self.h_r:g}) m above the extraction pump")

    def _pump_mass_flows(self):
        r = self.rho_pit
        return r * self.pumps["in"].q, r * self.pumps["fill"].q, r * self.pumps["out"].q

    def _check_fill(self, q_fill):
        if self.system == "agr" and q_fill != 0.0:
            raise ValueError(f"q_fill = {q_fill!r}: the AGR system has no fill pump; allowed value 0")

    def steady_state(self, q_in, q_out=None, q_fill=0.0, h=None):
        """Set the state to the steady flow for these pump rates at level ``h`` and return the outputs.

        The string and annulus carry the uniform mass flow ``rho_pit q_in`` with
        steady pressures (no time terms); the riser holds the equilibrium column
        of level ``h`` (default: current level, or the thesis level at
        construction). With ``q_in + q_fill != q_out`` the level starts to move
        on the first step. ``q_out`` defaults to ``q_in + q_fill``. Pump rates
        are applied at once (clipped to [0, q_max], with saturation flags).
        Time and the cumulative pumped masses are reset to zero.
        """
        q_fill = check_real("q_fill", q_fill, unit="m^3/s")
        self._check_fill(q_fill)
        if q_out is None:
            q_out = check_real("q_in", q_in, unit="m^3/s") + q_fill
        if h is None:
            h = getattr(self, "h", None)
            if h is None:
                h = THESIS_LEVEL[self.system]
        h = check_real("h", h, lo=0.0, hi=self.h_r, lo_open=True, hi_open=True,
                       unit="m (mud level above the pump must lie inside (0, h_r))")
        self.pumps["in"].set(q_in)
        self.pumps["out"].set(q_out)
        self.pumps["fill"].set(q_fill)
        self.t = 0.0
        self.mass_in_total = 0.0
        self.mass_out_total = 0.0
        self.iterations = 0
        w_in = self._pump_mass_flows()[0]
        self.w = np.full(self.grid.n_cells, w_in)
        self.h = h
        self.M, p_out, _, _ = self.riser.state(h)
        self.p = self.hyd.steady_pressures(self.w, p_out)
        self.m = self.hyd.mass(self.p)
        self.y = self.hyd.steady_top(self.p, w_in)
        self.w_t = w_in
        self.m_top = self.hyd.top_mass(self.y)
        self.rest_time = np.where(self.w == 0.0, 0.0, np.nan)
        self.dsv_shut = bool(self.hyd.dsv and w_in == 0.0)
        self._reset_zones()
        return self.outputs()

    def _reset_zones(self):
        """No influx in the well, no exchange so far (zones of :mod:`mpdlib.plant.wellsim.zones`)."""
        self.m_x = np.zeros(self.grid.n_cells)
        self.m_x_riser = 0.0
        self.hyd.set_tracer(self.m_x)
        self.hyd.zx.set_gradient(self.p)
        nz = len(self.hyd.zx.zones)
        self.zone_q = np.zeros(nz)
        self.zone_volume = np.zeros(nz)
        self.mass_influx_total = 0.0
        self.mass_loss_total = 0.0

    reset = steady_state

    def step(self, dt, q_in, q_out, q_fill=0.0):
        """Advance ``dt`` seconds with the commanded rates held (zero-order hold); return the outputs.

        Commands are clipped to each pump's ``[0, q_max]`` (flagged in
        ``sat_*``) and rate-limited. Raises :class:`WellLevelError` if the level
        leaves ``(0, h_r)``; the state (pump rates included) is then left at the
        start of the failing substep.
        """
        dt = check_positive("dt", dt, "s")
        self._check_fill(check_real("q_fill", q_fill, unit="m^3/s"))
        self.pumps["in"].command(q_in)
        self.pumps["out"].command(q_out)
        self.pumps["fill"].command(q_fill)
        n = self.config.substeps
        h_sub = dt / n
        for _ in range(n):
            saved = [(pump, pump.q, pump.rate_limited) for pump in self.pumps.values()]
            for pump in self.pumps.values():
                pump.advance(h_sub)
            try:
                self._substep(h_sub)
            except WellLevelError:
                for pump, q, lim in saved:
                    pump.q, pump.rate_limited = q, lim
                raise
        return self.outputs()

    def _substep(self, dt):
        w_in, w_fill, w_out = self._pump_mass_flows()
        exchange = None
        if self.hyd.zx:
            X = self.m_x / self.m
            Xu = self.hyd.upwind_fractions(X, self.m_x_riser / self.M, self.w)
            self.hyd.zx.set_gradient(self.p)
            exchange = (X, Xu, self.t + dt)
        y, w_t, p, w, h, stuck, it = self.hyd.solve_step(
            (self.y, self.w_t, self.p, self.w, self.h), (self.y, self.w_t, self.m, self.w, self.M), dt,
            w_in, w_fill, w_out, self.rest_time, self.dsv_shut, exchange)
        self._check_level(h, self.t + dt)
        # advance the masses with the converged fluxes (exact conservation)
        m_top = self.m_top + dt * (w_in - w_t)
        if y >= 0.0 or m_top >= 0.0:        # full at the end of the step: w_t refills exactly
            w_t = w_in + self.m_top / dt
            m_top, y = 0.0, max(y, 0.0)
        else:
            y = m_top * self.config.g / self.hyd.A_s
        w_up = np.empty_like(w)
        w_up[0] = w_t
        w_up[1:] = w[:-1]
        m = self.m + dt * (w_up - w)
        if exchange is not None:    # the zones' exchange at the converged pressures, and the influx carried along
            s, s_x, _, _, q = self.hyd.zx.sources(p, self.hyd.density(p), X, self.t + dt)
            m += dt * s
            Xu_up = np.concatenate([[0.0], Xu[:-1]])
            m_x = self.m_x + dt * (s_x + Xu_up * w_up - Xu * w)
            m_x_riser = self.m_x_riser + dt * Xu[-1] * w[-1]
        M = self.M + dt * (w[-1] + w_fill - w_out)
        h = self.riser.level(M, h)
        self._check_level(h, self.t + dt)
        if exchange is not None:
            inf = self.hyd.zx.influx
            self.m_x, self.m_x_riser = m_x, m_x_riser
            self.hyd.set_tracer(m_x)
            self.zone_q = q
            self.zone_volume = self.zone_volume + dt * q
            w_x = self.hyd.zx.rho_x * float(q[inf].sum())          # influx mass rate; s sums influx - loss
            self.mass_influx_total += dt * w_x
            self.mass_loss_total += dt * (w_x - float(s.sum()))
        self.m, self.M, self.w, self.h = m, M, w, h
        self.y, self.w_t, self.m_top = y, w_t, m_top
        self.rest_time = np.where(stuck, np.where(np.isfinite(self.rest_time), self.rest_time + dt, 0.0), np.nan)
        if self.hyd.dsv:        # the valve shuts below its closing flow and opens when it passes flow again
            fb = self.grid.bit_face
            self.dsv_shut = (stuck[fb] if self.dsv_shut
                             else bool(w[fb] < self.rho_pit * self.config.string.dsv_close_flow))
        self.p = self.hyd.pressure_from_mass(m)
        self.mass_in_total += dt * (w_in + w_fill)
        self.mass_out_total += dt * w_out
        self.t += dt
        self.iterations = it

    # ---- outputs ----------------------------------------------------------------------
    def info(self):
        """Key numbers of the discretised well (SI): grid, volumes, wave speed, temperatures."""
        g, ann = self.grid, self.annulus_slice()
        c = self.mud.sound_speed
        path = 2.0 * self.d - self.h_r
        T = self.config.temperature
        return {
            "system": self.system, "n_string": g.n_string, "n_annulus": g.n_annulus,
            "dz_string": self.d / g.n_string, "dz_annulus": (self.d - self.h_r) / g.n_annulus,
            "volume_string": g.volume[:g.n_string].sum(), "volume_annulus": g.volume[ann].sum(),
            "volume_riser": self.A * self.h, "sound_speed": c, "wave_transit_time": path / c,
            "rho_pit": self.rho_pit, "T_seabed": T.at(self.h_r), "T_bit": T.at(self.d),
            "q_eps": self.config.q_eps, "string_valve": self.config.string.valve,
            "dsv_crack": self.hyd.crack if self.hyd.dsv else None, "p_gas": self.hyd.p_gas,
            "laminar": self.config.laminar,
        }

    @property
    def n_cells(self):
        """Number of control volumes (string + annulus)."""
        return self.grid.n_cells

    def p_out(self):
        """Pressure at the extraction-pump inlet, eq. (1) of :mod:`mpdlib.plant.wellsim.riser` (Pa)."""
        return self.riser.top_pressure(self.h) + self.config.g * self.M / self.A

    def annulus_slice(self):
        """Index slice of the annulus cells in the state arrays."""
        return slice(self.grid.n_string, self.grid.n_cells)

    def outputs(self):
        """Outputs at the current time (SI); see the module docstring for the keys."""
        ns = self.grid.n_string
        ann = self.annulus_slice()
        m_ann = self.m[ann].sum() + self.M
        v_ann = self.grid.volume[ann].sum() + self.A * self.h
        w_bit = self.w[ns - 1]
        rho_bit = self.hyd.density(self.p)[ns - 1]
        pi, po, pf = self.pumps["in"], self.pumps["out"], self.pumps["fill"]
        _, p_bs, bhp = self.hyd.end_pressures(self.p, self.w, self.rho_pit * pi.q)
        return {
            "t": self.t, "p_out": self.p_out(), "bhp": bhp,
            "h": self.h, "rho_a": m_ann / v_ann,
            "p_standpipe": self.hyd.p_gas + max(self.y, 0.0),
            "q_bit": w_bit / rho_bit, "mud_mass": self.m.sum() + self.M + self.m_top,
            "q_in": pi.q, "q_out": po.q, "q_fill": pf.q,
            "sat_in": pi.saturated, "sat_out": po.saturated, "sat_fill": pf.saturated,
            # extras
            "rho_riser": self.M / (self.A * self.h), "rho_a_hyd": self._hydrostatic_density(),
            "w_bit": w_bit, "mass_in_total": self.mass_in_total, "mass_out_total": self.mass_out_total,
            "riser_mass": self.M, "rate_limited_in": pi.rate_limited, "rate_limited_out": po.rate_limited,
            "rate_limited_fill": pf.rate_limited, "p_bit_string": p_bs,
            "newton_iterations": self.iterations, "string_drained_m": self.drained_length(),
            "dsv_open": bool(self.hyd.dsv and not self.dsv_shut), "n_stuck": int(np.isfinite(self.rest_time).sum()),
            **self._zone_outputs(),
        }

    def _zone_outputs(self):
        """Influx and loss: present rates (m^3/s at the zones), volumes and masses since the reset."""
        inf = self.hyd.zx.influx
        return {"q_influx": float(self.zone_q[inf].sum()), "q_loss": float(self.zone_q[~inf].sum()),
                "influx_volume": float(self.zone_volume[inf].sum()), "loss_volume": float(self.zone_volume[~inf].sum()),
                "mass_influx_total": self.mass_influx_total, "mass_loss_total": self.mass_loss_total,
                "influx_annulus_kg": float(self.m_x.sum()), "influx_riser_kg": self.m_x_riser}

    def drained_length(self):
        """Length of string above the mud (m): where the pressure down the string reaches the gas pressure.

        Along the virtual column of the drained length (top pressure ``p_gas + y``, :mod:`hydraulics
        <mpdlib.plant.wellsim.hydraulics>`) the pressure rises to ``p_gas`` at the mud surface; linear
        between the cell centres. 0 while the string is full.
        """
        if self.y >= 0.0:
            return 0.0
        ns = self.grid.n_string
        z = np.concatenate([[0.0], self.grid.z_cell[:ns]])
        p = np.concatenate([[self.hyd.p_gas + self.y], self.p[:ns]])
        k = int(np.argmax(p >= self.hyd.p_gas))
        if p[k] < self.hyd.p_gas:            # the whole string is drained
            return float(self.d)
        return float(z[k - 1] + (self.hyd.p_gas - p[k - 1]) / (p[k] - p[k - 1]) * (z[k] - z[k - 1]))

    def _hydrostatic_density(self):
        """Depth-weighted mean density of annulus and riser, ``int rho dz / (d - h_r + h)``."""
        ann = self.annulus_slice()
        dz = np.diff(self.grid.s_edges)[ann]
        col = np.dot(self.hyd.density(self.p)[ann], dz) + self.M / self.A
        return col / (self.d - self.h_r + self.h)

    def pressure_profile(self, n_riser=50):
        """Pressure along depth at the current state.

        Returns
        -------
        dict
            ``z_string``, ``p_string``: string top (standpipe), cell centres, and
            just above the nozzles (in a drained length, the gas pressure above the mud); ``z_annulus``, ``p_annulus``: from the bit
            (BHP) up the annulus cell centres to the pump (p_out), the riser mud
            column to its surface, and the seawater column (AGR) or the air (ORS)
            to the rig; all depths in m below the rig, pressures in Pa.
        """
        g, ns = self.grid, self.grid.n_string
        _, p_bs, bhp = self.hyd.end_pressures(self.p, self.w, self.rho_pit * self.pumps["in"].q)
        z_s = np.concatenate([[0.0], g.z_cell[:ns], [self.d]])
        p_s = np.concatenate([[self.hyd.p_gas + max(self.y, 0.0)], self.p[:ns], [p_bs]])
        p_s[z_s < self.drained_length()] = self.hyd.p_gas       # the drained length holds only gas
        zr, pr = self.riser.profile(self.h, n_riser)
        z_a = [self.d] + list(g.z_cell[ns:]) + [self.h_r] + list(reversed(zr))[1:]
        p_a = [bhp] + list(self.p[ns:]) + [self.p_out()] + list(reversed(pr))[1:]
        z_top = self.h_r - self.h
        if z_top > 0.0:
            z_a.append(0.0)
            p_a.append(self.config.p0)
        return {"z_string": z_s, "p_string": p_s, "z_annulus": np.array(z_a), "p_annulus": np.array(p_a)}

    def friction_curve(self, q_in, h=None):
        """Steady BHP, p_out and standpipe pressure against a steady main-pump rate.

        For each ``q_in`` (m^3/s, array) the steady state with ``q_out = q_in + q_fill``
        (here ``q_fill = 0``) at fixed level ``h`` (default: current level) is
        computed; the simulator's own state is left unchanged. ``friction`` is
        ``bhp - bhp(q = 0)``: the annulus friction seen in the BHP (thesis figure 4.1).

        Returns
        -------
        dict of arrays: ``q_in``, ``bhp``, ``p_out``, ``p_standpipe``, ``friction``, ``bhp_static``.
        """
        q = np.atleast_1d(np.asarray(q_in, dtype=float))
        for v in q:
            check_real("q_in", float(v), lo=0.0, unit="m^3/s")
        h = self.h if h is None else check_real("h", h, lo=0.0, hi=self.h_r, lo_open=True, hi_open=True,
                                               unit="m")
        _, p_out, _, _ = self.riser.state(h)
        out = {k: np.empty(q.shape) for k in ("bhp", "p_standpipe")}
        p_guess = None
        for i, qi in enumerate(q):
            w = np.full(self.grid.n_cells, self.rho_pit * qi)
            p = self.hyd.steady_pressures(w, p_out, p_guess)
            p_guess = p
            _, _, out["bhp"][i] = self.hyd.end_pressures(p, w, self.rho_pit * qi)
            out["p_standpipe"][i] = self.hyd.p_gas + max(self.hyd.steady_top(p, self.rho_pit * qi), 0.0)
        w0 = np.zeros(self.grid.n_cells)
        bhp0 = self.hyd.bhp(self.hyd.steady_pressures(w0, p_out), w0)
        out.update(q_in=q, p_out=np.full(q.shape, p_out), friction=out["bhp"] - bhp0,
                   bhp_static=np.full(q.shape, bhp0))
        return out


def friction_curve(q_in, system="agr", h=None, **kw):
    """Steady BHP against steady ``q_in`` (m^3/s) for a fresh simulator; see :meth:`WellSimulator.friction_curve`."""
    return WellSimulator(system, h0=h, **kw).friction_curve(q_in)
