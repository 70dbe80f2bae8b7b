"""Discrete PI controller with actuator limits and anti-windup (thesis chapter 8).

The thesis controls the bottom-hole pressure with "a PI-controller" on the
pumps (section 8, ref. [13]) without giving its form; this module fixes one,
with everything a sampled implementation has to decide written out: the
sample time, the actuator range and rate limit, the anti-windup rule, the
feed-forward and the bumpless reset.

Everything is SI and in the units of the loop: the measurement ``y`` and the
reference ``r`` in their unit (Pa for BHP), the output ``u`` in the
actuator's unit (m^3/s for a pump), the gain ``Kp`` in output units per
measurement unit, times in s.

Control law, positional form, at sample ``k`` (``t_k = k Ts``)::

    e_k      = r_k - y_k
    p_k      = Kp e_k
    v_k      = b_k + p_k + I_k + f_k                       (u_unsat)
    lo_k     = max(u_min, u_{k-1} - rate_max Ts)
    hi_k     = min(u_max, u_{k-1} + rate_max Ts)
    u_k      = min(max(v_k, lo_k), hi_k)                   (u, applied)
    I_{k+1}  = I_k + g_k Kp Ts/Ti e_k + Ts/Tt d_k          (back-calculation)
    I_{k+1}  = I_k + (0 if push_k else 1) Kp Ts/Ti e_k     (clamping)
    I_{k+1}  = I_k + Kp Ts/Ti e_k                          (none)

with the bias ``b_k`` (``u0`` unless given per step), the feed-forward
``f_k``, and the back-calculation signal ``d_k``, gate ``g_k`` and test ``push_k`` defined in
:class:`PIController`. ``u_k`` is held over ``[t_k, t_{k+1})`` (zero-order
hold). Clipping to ``[u_min, u_max]`` and then to the rate window equals
clipping once to ``[lo_k, hi_k]``, which is never empty because ``u_{k-1}``
lies in ``[u_min, u_max]``.

The tuning rules (SIMC, Skogestad 2003) are in :mod:`mpdlib.control.tuning`.

References
----------
S. Skogestad, "Simple analytic rules for model reduction and PID controller
tuning", Journal of Process Control 13 (2003) 291-309.

K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA 2006, section 3.5
(integrator windup, back-calculation and tracking time).
"""

import math
from dataclasses import dataclass

from mpdlib.validate import check_choice, check_positive, check_real

ANTI_WINDUP = ("back-calculation", "clamping", "none")


@dataclass(frozen=True)
class PITerms:
    """The terms of one controller step, for logging.

    Attributes
    ----------
    e : float
        Control error ``r - y``.
    p : float
        Proportional term ``Kp e``.
    i : float
        Integral term ``I_k`` used in this step's output (before its update).
    ff : float
        Feed-forward ``f_k``.
    u_bias : float
        Bias ``b_k``.
    u_unsat : float
        Unlimited output ``v_k = b_k + p + i + ff``.
    u : float
        Applied output ``u_k`` (after the rate limit and the saturation).
    saturated : bool
        ``v_k < u_min`` or ``v_k > u_max``: the actuator range clipped the output.
    rate_limited : bool
        The range-clipped output ``min(max(v_k, u_min), u_max)`` lay more than
        ``rate_max Ts`` from ``u_{k-1}``: the rate limit clipped it.
    """

    e: float
    p: float
    i: float
    ff: float
    u_bias: float
    u_unsat: float
    u: float
    saturated: bool
    rate_limited: bool


def _clip(x, lo, hi):
    return min(max(x, lo), hi)


class PIController:
    r"""Discrete positional PI controller with limits, feed-forward and anti-windup.

    Parameters
    ----------
    Kp : float
        Proportional gain, output units per measurement unit. Its sign is the
        direction of action: ``Kp > 0`` is direct acting (``u`` rises when
        ``y`` is below ``r``), ``Kp < 0`` is reverse acting. For BHP control
        with the extraction pump, BHP falls when ``q_out`` rises, so
        ``Kp < 0``. ``Kp = 0`` is allowed (pure feed-forward).
    Ti : float or None
        Integral time, s, ``> 0``; ``None`` or ``inf`` gives a P-only
        controller (``I`` then stays at the constant offset set by
        :meth:`reset`).
    Ts : float
        Sample time, s, ``> 0``: :meth:`step` is called once every ``Ts``.
    u_min, u_max : float or None
        Actuator range, ``u_min < u_max``; ``None`` for no bound.
    rate_max : float or None
        Largest ``|du/dt|``, output units per s, ``> 0``: ``|u_k - u_{k-1}|
        <= rate_max Ts``. ``None`` for no rate limit.
    u0 : float
        Initial output ``u_{-1}`` and bias ``b`` (default 0); must lie in
        ``[u_min, u_max]``.
    Tt : float or None
        Tracking time of the back-calculation, s, ``> Ts/2``. Default
        ``max(Ti/2, Ts)`` (see the notes). Only for ``anti_windup="back-calculation"``
        with an integrator; giving it otherwise is refused.
    anti_windup : {"back-calculation", "clamping", "none"}
        How the integrator is kept from winding up while the output is
        limited; ``"none"`` is kept only to demonstrate windup.

    Notes
    -----
    Integrator update, forward Euler, with the increment ``D = Kp Ts/Ti e_k``
    and the test "``D`` points into the active limit",
    ``push_k = (v_k > hi_k and D > 0) or (v_k < lo_k and D < 0)``:

    ``"none"``
        ``I_{k+1} = I_k + D``.
    ``"clamping"`` (conditional integration)
        ``I_{k+1} = I_k`` if ``push_k``, else ``I_k + D``.
    ``"back-calculation"`` (Åström and Hägglund 2006, section 3.5)
        ``I_{k+1} = I_k + g_k D + (Ts/Tt) d_k`` with the feed-forward-free
        output ``w_k = b_k + p_k + I_k`` and

        ``d_k = min(max(w_k, u_min - max(f_k, 0)), u_max + max(-f_k, 0)) - w_k``,
        ``g_k = 0`` if ``d_k = 0`` and ``push_k``, else ``g_k = 1``.

        Without feed-forward and rate limit this is exactly the textbook
        rule ``I_{k+1} = I_k + D + (Ts/Tt)(u_k - v_k)``. The tracking
        time ``Tt`` then sets how fast the integrator is pulled back:
        during saturation with constant error
        ``I_{k+1} - I* = (1 - Ts/Tt)(I_k - I*)`` (stable for ``Tt > Ts/2``)
        with the equilibrium ``v* - u_lim = (Tt/Ti) Kp e``, so the
        integrator stays bounded and the unlimited output sits only a
        fraction ``Tt/Ti`` of the proportional term beyond the limit.

        Two departures from the textbook rule, both so that **the
        feed-forward never winds the integrator**:

        * The range tracking acts on the feed-forward-free output ``w_k``
          and lets it anywhere between the range without and with the
          feed-forward, ``[u_min - f+, u_max + f-]`` (the hull of
          ``[u_min, u_max]`` and ``[u_min - f_k, u_max - f_k]``). The
          textbook rule instead pulls ``I`` until ``v_k`` is back at the
          limit, i.e. it absorbs the feed-forward's excess into ``I`` (an
          offset that stays after the feed-forward returns; with ``Kp = 0``
          it never goes away).
        * The rate limit is handled by conditional integration (``g_k``),
          not by tracking: the rate window ``u_{k-1} +- rate_max Ts`` moves
          with every feed-forward change, and tracking it would absorb any
          feed-forward step that is faster than the actuator (the pump
          ramping behind a connection feed-forward). The same ``g_k``
          freezes ``D`` when the feed-forward alone holds the output at a
          limit and the error pushes the same way.

        Consequences (tested): with ``e = 0`` no feed-forward sequence moves
        ``I`` as long as ``b + I`` lies in ``[u_min, u_max]``; with
        ``Kp = 0`` the output is the feed-forward, clipped and rate limited.

    Default tracking time ``Tt = max(Ti/2, Ts)``. During saturation the
    integrator settles at ``I* = u_lim - b - f - (1 - Tt/Ti) p``: ``Tt``
    decides how much of the proportional kick the integrator cancels. With
    ``Tt << Ti`` (e.g. ``sqrt(Ti Ts)``, the sampled analogue of Åström and
    Hägglund's ``sqrt(Ti Td)``) it cancels nearly all of it, and once the
    error falls the leftover integral of the opposite sign is removed only
    by the slow integral action (time ``Ti``); with ``Tt = Ti`` the tracking
    is as slow as the windup it should undo. ``Ti/2`` halves the
    cancellation and still tracks twice as fast as the integrator winds.
    Measured in scratch runs (the first-order plant of
    ``tests/test_controller.py``, and an AGR riser-level integrator,
    ``Ti = 1202`` s, ``Ts = 1`` s, pinned at the 2000 l/min limit by a
    10 bar friction loss): ``Ti/2`` gives 1-16 % less IAE after
    saturation than ``sqrt(Ti Ts)``, at the price of a 6 % undershoot after
    an unreachable set point; ``Tt = Ti`` overshoots the riser loop by
    0.8 bar. The floor ``Ts`` keeps ``Ts/Tt <= 1``, so the
    tracking never over-corrects (it must stay ``> Ts/2`` to be stable).

    Bumpless transfer: :meth:`reset` with the current output, reference and
    measurement sets ``I`` so that the next :meth:`step` with the same ``r``,
    ``y`` and ``ff`` returns that output unchanged.

    After every :meth:`step` the terms are in :attr:`terms` (a
    :class:`PITerms`) and, for convenience, in the attributes ``e``, ``p``,
    ``i``, ``ff``, ``u_bias``, ``u_unsat``, ``u``, ``saturated`` and
    ``rate_limited``. The integrator state for the next step is
    :attr:`integral`.

    Examples
    --------
    >>> c = PIController(Kp=2.0, Ti=10.0, Ts=1.0, u_min=0.0, u_max=5.0)
    >>> c.step(1.0, 0.0)          # p = 2, i = 0
    2.0
    >>> c.step(1.0, 0.0)          # i = 2 * 1/10 * 1
    2.2
    """

    def __init__(self, Kp, Ti, Ts, u_min=None, u_max=None, rate_max=None, u0=0.0, Tt=None,
                 anti_windup="back-calculation"):
        self.Kp = check_real("Kp", Kp, unit="output unit per measurement unit")
        if Ti is None or (isinstance(Ti, (int, float)) and not isinstance(Ti, bool) and Ti == math.inf):
            self.Ti = None
        else:
            self.Ti = check_real("Ti", Ti, lo=0.0, lo_open=True, unit="s (or None / inf for P-only)")
        self.Ts = check_positive("Ts", Ts, "s")
        self.u_min = -math.inf if u_min is None else check_real("u_min", u_min, unit="(or None)")
        self.u_max = math.inf if u_max is None else check_real("u_max", u_max, unit="(or None)")
        if not self.u_min < self.u_max:
            raise ValueError(f"u_max = {self.u_max:g} must exceed u_min = {self.u_min:g}; "
                             f"allowed range ({self.u_min:g}, inf]")
        self.rate_max = math.inf if rate_max is None else check_positive(
            "rate_max", rate_max, "output unit per s (or None)")
        self.u0 = check_real("u0", u0, lo=self.u_min if u_min is not None else None,
                             hi=self.u_max if u_max is not None else None)
        self.anti_windup = check_choice("anti_windup", anti_windup, ANTI_WINDUP)
        if Tt is not None:
            if self.Ti is None:
                raise ValueError(f"Tt = {Tt!r} given but Ti is None (P-only): there is no integrator to track")
            if self.anti_windup != "back-calculation":
                raise ValueError(f"Tt = {Tt!r} is only used with anti_windup = 'back-calculation', "
                                 f"not {self.anti_windup!r}")
            self.Tt = check_real("Tt", Tt, lo=self.Ts / 2.0, lo_open=True, unit="s (> Ts/2)")
        elif self.Ti is not None:
            self.Tt = max(self.Ti / 2.0, self.Ts)
        else:
            self.Tt = None
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, u=None, r=None, y=None, ff=0.0):
        """Reset the state, optionally bumplessly to a given output.

        Parameters
        ----------
        u : float, optional
            Output the actuator has now; must lie in ``[u_min, u_max]``.
            Default ``u0`` (with ``I = 0``, the state after construction).
        r, y : float, optional
            Current reference and measurement (both or neither). With them,
            ``I = u - b - Kp (r - y) - ff``, so the next :meth:`step` with
            the same ``r``, ``y`` and ``ff`` returns ``u``; without them the
            error is taken as zero, ``I = u - b - ff``.
        ff : float
            Current feed-forward.
        """
        if (r is None) != (y is None):
            raise ValueError(f"reset needs both r and y or neither; got r = {r!r}, y = {y!r}")
        ff = check_real("ff", ff)
        b = self.u0
        if u is None:
            if r is not None:
                raise ValueError("reset with r and y needs u (the output to hold bumplessly)")
            u, I, e = self.u0, 0.0, 0.0
        else:
            u = check_real("u", u, lo=None if self.u_min == -math.inf else self.u_min,
                           hi=None if self.u_max == math.inf else self.u_max)
            e = 0.0 if r is None else check_real("r", r) - check_real("y", y)
            I = u - b - self.Kp * e - ff
        self._I = I
        self._u = u
        self.terms = PITerms(e=e, p=self.Kp * e, i=I, ff=ff, u_bias=b, u_unsat=u, u=u,
                             saturated=False, rate_limited=False)

    def clear_integral(self):
        """Set the integrator state to zero, keeping the last output (for the rate limit): the next
        :meth:`step` with zero error returns the bias plus the feed-forward, clipped and rate limited."""
        self._I = 0.0

    @property
    def integral(self):
        """Integrator state ``I_{k+1}`` that the next :meth:`step` will use."""
        return self._I

    # --------------------------------------------------------------- the law
    def step(self, r, y, ff=0.0, u_bias=None):
        """Advance one sample and return the applied output ``u_k``.

        Parameters
        ----------
        r, y : float
            Reference and measurement at ``t_k`` (finite).
        ff : float
            Feed-forward ``f_k``, added before the limits; it does not enter
            the integrator (see the class notes).
        u_bias : float, optional
            Bias ``b_k`` for this step only; default ``u0``.

        Returns
        -------
        float
            ``u_k``, within ``[u_min, u_max]`` and within ``rate_max Ts`` of
            ``u_{k-1}``.
        """
        r = check_real("r", r)
        y = check_real("y", y)
        f = check_real("ff", ff)
        b = self.u0 if u_bias is None else check_real("u_bias", u_bias)

        e = r - y                                                  # e_k = r_k - y_k
        p = self.Kp * e                                            # p_k = Kp e_k
        I = self._I
        v = b + p + I + f                                          # v_k = b_k + p_k + I_k + f_k
        dmax = self.rate_max * self.Ts
        lo = max(self.u_min, self._u - dmax)                       # lo_k = max(u_min, u_{k-1} - rate_max Ts)
        hi = min(self.u_max, self._u + dmax)                       # hi_k = min(u_max, u_{k-1} + rate_max Ts)
        u = _clip(v, lo, hi)                                       # u_k = min(max(v_k, lo_k), hi_k)
        s = _clip(v, self.u_min, self.u_max)
        saturated = v < self.u_min or v > self.u_max
        rate_limited = s < lo or s > hi

        if self.Ti is not None:
            D = self.Kp * self.Ts / self.Ti * e                    # D = Kp Ts/Ti e_k
            pushes = (v > hi and D > 0.0) or (v < lo and D < 0.0)  # D points into the active limit
            if self.anti_windup == "none":
                I_next = I + D
            elif self.anti_windup == "clamping":
                I_next = I if pushes else I + D
            else:
                w = b + p + I                                      # feed-forward-free output
                d = _clip(w, self.u_min - max(f, 0.0), self.u_max + max(-f, 0.0)) - w
                g = 0.0 if (d == 0.0 and pushes) else 1.0
                I_next = I + g * D + self.Ts / self.Tt * d         # I_{k+1} = I_k + g D + Ts/Tt d_k
        else:
            I_next = I
        self._I = I_next
        self._u = u
        self.terms = PITerms(e=e, p=p, i=I, ff=f, u_bias=b, u_unsat=v, u=u,
                             saturated=saturated, rate_limited=rate_limited)
        return u

    # ----------------------------------------------------- logging shortcuts
    e = property(lambda self: self.terms.e, doc="Last control error ``r - y``.")
    p = property(lambda self: self.terms.p, doc="Last proportional term.")
    i = property(lambda self: self.terms.i, doc="Last integral term (the one in the last output).")
    ff = property(lambda self: self.terms.ff, doc="Last feed-forward.")
    u_bias = property(lambda self: self.terms.u_bias, doc="Last bias.")
    u_unsat = property(lambda self: self.terms.u_unsat, doc="Last unlimited output.")
    u = property(lambda self: self.terms.u, doc="Last applied output.")
    saturated = property(lambda self: self.terms.saturated, doc="Whether the range clipped the last output.")
    rate_limited = property(lambda self: self.terms.rate_limited,
                            doc="Whether the rate limit clipped the last output.")

    def __repr__(self):
        return (f"PIController(Kp={self.Kp:g}, Ti={self.Ti!r}, Ts={self.Ts:g}, u_min={self.u_min:g}, "
                f"u_max={self.u_max:g}, rate_max={self.rate_max:g}, u0={self.u0:g}, Tt={self.Tt!r}, "
                f"anti_windup={self.anti_windup!r})")
