"""BHP pressure control as a component of the simulation loop (thesis chapter 8).

:class:`PressureControl` is the controller of :func:`mpdlib.studies.loop.simulate`:
after each step it reads the BHP it acts on, measured (the true BHP plus sensor
noise, every step) or estimated (the filter's BHP at the delivered main-pump
flow), and returns the pump commands for the next step:

* the PI controller (:class:`~mpdlib.control.pi.PIController`) acts on the *net*
  extraction ``n = q_in + f + u``, with the next main-pump flow as its bias and
  the friction feed-forward ``f`` (:mod:`mpdlib.control.feedforward`) when
  given; BHP rises when ``n`` falls, so the controller is reverse acting
  (``Kp < 0`` in these units);
* :func:`mpdlib.control.allocation.split` turns ``n`` into the extraction- and
  fill-pump commands;
* the main pump follows its schedule.

For its first ``n_warm`` steps the loop is open at the initial steady flows, so
that the estimator has converged when the controller starts, as it would have on
a rig that circulates before a connection. Every active step is logged
(:attr:`PressureControl.log`) for the results table.
"""

from mpdlib import units
from mpdlib.control.allocation import split
from mpdlib.noise import NoiseStream
from mpdlib.validate import check_choice, check_int, check_positive, check_real

FEEDBACK = ("measured", "estimated")


class PressureControl:
    """PI control of BHP on the pumps, with a warm-up, for :func:`~mpdlib.studies.loop.simulate`.

    Parameters
    ----------
    pi : mpdlib.control.pi.PIController
        On the net extraction (m^3/s) against BHP (Pa).
    reference : callable
        ``reference(t)``: the set point at controller time ``t`` (s), Pa.
    schedule : mpdlib.studies.profiles.FlowProfile
        The main-pump schedule (its ``q_in`` column), controller time.
    system : {"agr", "ors"}
    feedback : {"measured", "estimated"}
    sigma_bhp : float
        Noise of the measured BHP, Pa.
    rng : numpy.random.Generator
        Its noise (one draw per active step, whatever the feedback).
    dt : float
        Controller sample time = the loop's step, s.
    n_warm : int
        Open-loop steps before the controller starts.
    feedforward : callable, optional
        ``feedforward(t)``: net-extraction feed-forward, m^3/s.
    pause_below : float
        Main-pump flow (m^3/s) below which the feedback pauses (default 0: never): the net extraction is then
        the bias plus the feed-forward, and the PI restarts from there without a bump (its integral starts
        again from zero) when the main pump is back above it. In a gelled well at rest the level
        does not reach the bit (the ``well-model`` chapter); feedback there only hides a level change that
        arrives when the pump restarts.
    setpoint : callable, optional
        ``setpoint(t)``: the set point the run is judged against, Pa, logged as ``ref_bar``; default
        ``reference``. It differs from the reference the PI tracks (logged as ``target_bar``) when the PI
        follows a planned trajectory around the set point.
    """

    def __init__(self, pi, reference, schedule, system, feedback, sigma_bhp, rng, dt, n_warm=0, feedforward=None,
                 setpoint=None, pause_below=0.0):
        self.pi, self.reference, self.schedule, self.system = pi, reference, schedule, system
        self.setpoint = reference if setpoint is None else setpoint
        self.pause_below = check_real("pause_below", pause_below, lo=0.0, unit="m^3/s")
        self.feedback = check_choice("feedback", feedback, FEEDBACK)
        self.sigma_bhp = check_positive("sigma_bhp", sigma_bhp, "Pa")
        self.noise = NoiseStream(rng)
        self.dt = check_positive("dt", dt, "s")
        self.n_warm = check_int("n_warm", n_warm, lo=0)
        self.feedforward = feedforward
        q0 = schedule.at(0.0)[0]
        self.steady = (q0, q0, 0.0)
        self.log = []

    def first(self):
        """The initial steady flows: main pump at its first value, extraction equal to it."""
        return self.steady

    def command(self, k, out, filt):
        """Pump commands held over the next step; logs the step once the controller is active."""
        if k < self.n_warm:
            return self.steady
        t = (k - self.n_warm) * self.dt
        bhp_est = filt.predict_bhp(out["q_in"])
        bhp_meas = out["bhp"] + self.sigma_bhp * self.noise.draw()
        y = bhp_meas if self.feedback == "measured" else bhp_est
        r = self.reference(t)
        paused = self.schedule.at(t)[0] < self.pause_below
        q_in_next = self.schedule.at(t + self.dt)[0]
        ff = 0.0 if self.feedforward is None else self.feedforward(t)
        if paused:                                    # open loop: bias + feed-forward, within the pump limits
            self.pi.clear_integral()
            n_net = self.pi.step(r, r, ff=ff, u_bias=q_in_next)
        else:
            n_net = self.pi.step(r, y, ff=ff, u_bias=q_in_next)
        q_out, q_fill = split(self.system, n_net)
        terms = self.pi.terms
        self.log.append({
            "t_s": t, "ref_bar": units.pa_to_bar(self.setpoint(t)), "target_bar": units.pa_to_bar(r), "bhp_meas_bar": units.pa_to_bar(bhp_meas),
            "bhp_est_bar": units.pa_to_bar(bhp_est), "bhp_used_bar": units.pa_to_bar(y),
            "q_out_cmd_lpm": units.m3s_to_lpm(q_out), "q_fill_cmd_lpm": units.m3s_to_lpm(q_fill),
            "u_p_lpm": units.m3s_to_lpm(terms.p), "u_i_lpm": units.m3s_to_lpm(terms.i),
            "u_ff_lpm": units.m3s_to_lpm(ff), "ctrl_saturated": float(terms.saturated), "paused": float(paused)})
        return q_in_next, q_out, q_fill
