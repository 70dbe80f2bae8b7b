"""SIMC tuning of the PI controller (Skogestad 2003) for the plants of chapter 8.

The riser level is an integrator (``dBHP/dt = K (q_in - q_out)``), so
:func:`pi_tuning_integrator` is the rule the pressure control uses;
:func:`pi_tuning_first_order` serves first-order plants (tests, examples).
"""

from mpdlib.validate import check_positive, check_real


def _effective_delay(Ts, theta):
    Ts = check_positive("Ts", Ts, "s")
    theta = check_real("theta", theta, lo=0.0, unit="s")
    return theta + Ts / 2.0


def pi_tuning_integrator(K, tau_c, Ts, theta=0.0):
    r"""SIMC PI settings for an integrating plant ``dy/dt = K u(t - theta)``.

    Skogestad (2003), rule for an integrating process ``k' e^{-theta s}/s``::

        theta_e = theta + Ts/2
        Kp      = 1 / (K (tau_c + theta_e))
        Ti      = 4 (tau_c + theta_e)

    The half sample ``Ts/2`` is the delay a zero-order hold adds to a sampled
    loop (Skogestad 2003, half rule for digital implementation).

    Without delay the continuous closed loop from ``r`` to ``y`` is, with
    ``tau = tau_c + theta_e``, ``(4 tau s + 1) / (2 tau s + 1)^2``: its step
    response ``1 - (1 - t/(2 tau)) exp(-t/(2 tau))`` peaks at ``t = 4 tau``
    at ``1 + exp(-2)`` (13.5 % overshoot) and passes 63.2 % at
    ``t = 0.87 tau``. A constant load disturbance at the plant input is
    rejected without offset.

    Parameters
    ----------
    K : float
        Integrator gain, y units per s per u unit, nonzero; its sign sets the
        sign of ``Kp``. For the riser level, ``dBHP/dt = K (q_in - q_out)``
        with ``K = (rho_a - rho_w) g / A``, e.g. ``0.083e5 / 0.652`` Pa/m^3
        for AGR; with ``q_out`` as the input the plant gain is ``-K`` (reverse
        acting).
    tau_c : float
        Desired closed-loop time constant, s, ``> 0``.
    Ts : float
        Sample time of the controller, s, ``> 0``.
    theta : float
        Plant delay, s, ``>= 0`` (default 0).

    Returns
    -------
    (Kp, Ti) : tuple of float
        Gain in u units per y unit (sign of ``K``) and integral time in s.
    """
    K = check_real("K", K)
    if K == 0.0:
        raise ValueError("K = 0 is not allowed: an integrating plant needs a nonzero gain; "
                         "allowed range (-inf, 0) or (0, inf)")
    tau_c = check_positive("tau_c", tau_c, "s")
    tau = tau_c + _effective_delay(Ts, theta)
    return 1.0 / (K * tau), 4.0 * tau


def pi_tuning_first_order(K, T, tau_c, Ts, theta=0.0):
    r"""SIMC PI settings for a first-order plant ``T dy/dt = -y + K u(t - theta)``.

    Skogestad (2003)::

        theta_e = theta + Ts/2
        Kp      = T / (K (tau_c + theta_e))
        Ti      = min(T, 4 (tau_c + theta_e))

    With ``Ti = T`` the controller zero cancels the plant pole and, without
    delay, the continuous closed loop is first order with time constant
    ``tau_c + theta_e``. The ``min`` detunes the integral time for a lag
    much slower than the closed loop (``T > 4 tau``), where the plant acts
    as an integrator and ``Ti = T`` would reject input disturbances slowly.

    Parameters
    ----------
    K : float
        Steady-state gain, nonzero (its sign sets the sign of ``Kp``).
    T : float
        Plant time constant, s, ``> 0``.
    tau_c : float
        Desired closed-loop time constant, s, ``> 0``.
    Ts : float
        Sample time, s, ``> 0``.
    theta : float
        Plant delay, s, ``>= 0``.

    Returns
    -------
    (Kp, Ti) : tuple of float
    """
    K = check_real("K", K)
    if K == 0.0:
        raise ValueError("K = 0 is not allowed: the plant needs a nonzero gain; allowed range (-inf, 0) or (0, inf)")
    T = check_positive("T", T, "s")
    tau_c = check_positive("tau_c", tau_c, "s")
    tau = tau_c + _effective_delay(Ts, theta)
    return T / (K * tau), min(T, 4.0 * tau)
