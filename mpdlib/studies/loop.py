"""One simulation loop for every study: plant -> sensors -> estimator -> controller -> pumps.

:func:`simulate` steps five components on one grid ``t_k = k dt``; every part
honours the same ``dt``. At step ``k``:

1. **plant**: ``reset`` to the controller's first command at ``k = 0``, else
   ``step(dt, *cmd)`` with the command of step ``k - 1`` held over
   ``(t_{k-1}, t_k]`` (zero-order hold); it returns the true outputs at ``t_k``,
   among them the flows the pumps delivered (saturated and rate-limited by the
   high-fidelity well);
2. **sensors**: ``flows(k, u)`` returns what the flow meters read of the
   delivered flows ``u`` (exact, or with a fault of :mod:`mpdlib.sensors.faults`:
   the plant keeps the true flows), and ``sample(k, p_out, bhp, q_in)`` the p_out
   sample and the BHP samples that arrive at ``t_k`` (late by mud pulse);
3. **estimator**: a :class:`~mpdlib.estimation.fusion.DelayedFusion` predicts
   into ``t_k`` with the flows read and fuses what arrived (a late sample at its
   own stamp); with a :class:`~mpdlib.estimation.guard.Guard` it first screens
   them, and gates every row before it is fused;
4. **controller**: ``command(k, out, filter)`` returns the pump commands for the
   next step (an open-loop :class:`Schedule`, or the PI pressure control of
   chapter 8);
5. **pumps**: the commands go to the plant at the next step.

A :class:`Recorder` keeps what each step produced; the study presets build
their tables from it (:mod:`mpdlib.studies.columns`). The components may carry
a leading runs axis (a batch: :class:`~mpdlib.estimation.batched.BatchedEKF`,
a batched :class:`~mpdlib.plant.design.DesignPlant` and
:class:`~mpdlib.sensors.telemetry.Telemetry`): the loop does not care.
"""

import numpy as np

from mpdlib.validate import check_int, check_positive


class Schedule:
    """Open-loop pump commands from a flow profile: the command after step ``k`` is the profile at ``t_k``.

    Parameters
    ----------
    profile : mpdlib.studies.profiles.FlowProfile
    dt : float
        Grid step, s.
    """

    def __init__(self, profile, dt):
        self.profile, self.dt = profile, check_positive("dt", dt, "s")

    def first(self):
        """The flows at ``t = 0`` (the plant starts steady at them)."""
        return self.profile.at(0.0)

    def command(self, k, out, filt):
        """Flows held over ``(t_k, t_{k+1}]``: the profile at ``t_k``."""
        return self.profile.at(k * self.dt)


class Recorder:
    """What every step produced: plant outputs, samples, and the filter's state, covariance and trace.

    Parameters
    ----------
    store_P : bool
        Keep the full covariance of every step (else only its diagonal).
    on_step : callable, optional
        ``on_step(k, out, filt)`` after each step, for quantities a preset computes
        on the fly (e.g. NEES without storing ``P``).
    """

    def __init__(self, store_P=True, on_step=None):
        self.store_P, self.on_step = store_P, on_step
        self.out, self.x, self.P, self.P_diag, self.trace = [], [], [], [], []
        self.z_pout, self.arrival = [], []
        self.innov, self.innov_S = {}, {}
        self.flags = []

    def on_update(self, k, filt):
        """Hook for :class:`~mpdlib.estimation.fusion.DelayedFusion`: the innovation of (the last re-run of) step ``k``."""
        self.innov[k], self.innov_S[k] = filt.innovation()

    def record(self, k, out, z_pout, arrivals, filt, flags=None):
        """Keep step ``k`` (``flags``: the guard's flags of the step, :data:`mpdlib.estimation.guard.FLAG_KEYS`)."""
        self.out.append(out)
        if flags is not None:
            self.flags.append(dict(flags))
        self.z_pout.append(z_pout)
        self.arrival.append(arrivals[-1] if arrivals else None)
        x, P = filt.x_phys, filt.P_phys
        self.x.append(np.array(x))
        self.P_diag.append(np.diagonal(P, axis1=-2, axis2=-1).copy())
        if self.store_P:
            self.P.append(np.array(P))
        self.trace.append(filt.trace())
        if self.on_step is not None:
            self.on_step(k, out, filt)

    # --- arrays over the steps ------------------------------------------------
    def series(self, key):
        """Plant output ``key`` over the steps, shape ``(N,)`` or ``(N, R)``."""
        return np.array([o[key] for o in self.out], dtype=float)

    def states(self):
        """Estimates ``(N, [R,] n)`` and, if kept, covariances ``(N, [R,] n, n)``."""
        return np.array(self.x), (np.array(self.P) if self.store_P else None)

    def innovations(self, start=0):
        """Innovations ``(N', [R,] 2)`` and their covariances ``(N', [R,] 2, 2)`` of the steps from ``start`` on.

        Over the slots (p_out, BHP), NaN where a measurement was absent (see :meth:`on_update`).
        """
        steps = range(start, len(self.out))
        return np.array([self.innov[k] for k in steps]), np.array([self.innov_S[k] for k in steps])


def simulate(plant, sensors, fusion, controller, n_steps, dt, recorder=None):
    """Run the loop of the module docstring for ``n_steps`` grid steps of ``dt`` seconds.

    Parameters
    ----------
    plant : object
        ``reset(q_in, q_out, q_fill)`` and ``step(dt, q_in, q_out, q_fill)``, returning
        output dicts with the keys of :data:`mpdlib.plant.OUTPUT_KEYS`.
    sensors : mpdlib.sensors.telemetry.Telemetry
        Built with the same ``dt``.
    fusion : mpdlib.estimation.fusion.DelayedFusion
        The estimator (its filter built with the same ``dt``).
    controller : object
        ``first()`` and ``command(k, out, filter)`` (e.g. :class:`Schedule`).
    n_steps : int
        Steps including ``k = 0``.
    dt : float
        Grid step, s.
    recorder : Recorder, optional

    Returns
    -------
    Recorder or None
    """
    n_steps = check_int("n_steps", n_steps, lo=1)
    dt = check_positive("dt", dt, "s")
    for name, part_dt in (("sensors", getattr(sensors, "dt", dt)), ("estimator", getattr(fusion.filter, "dt", dt))):
        if abs(part_dt - dt) > 1e-12 * dt:
            raise ValueError(f"the {name} step is {part_dt:g} s but the loop steps dt = {dt:g} s; "
                             f"every part must honour the loop's dt")
    if recorder is not None and fusion.on_update is None:
        fusion.on_update = recorder.on_update
    cmd = controller.first()
    for k in range(n_steps):
        out = plant.reset(*cmd) if k == 0 else plant.step(dt, *cmd)
        u = (out["q_in"], out["q_out"], out["q_fill"])
        u_read = sensors.flows(k, u)
        z_pout, arrivals = sensors.sample(k, out["p_out"], out["bhp"], u[0])
        fusion.step(u_read, z_pout, arrivals)
        cmd = controller.command(k, out, fusion.filter)
        if recorder is not None:
            guard = getattr(fusion, "guard", None)
            recorder.record(k, out, z_pout, arrivals, fusion.filter, None if guard is None else guard.flags)
    return recorder
