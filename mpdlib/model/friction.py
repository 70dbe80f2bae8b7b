"""The friction family of thesis chapter 4.

Every model is linear in its parameters, ``F(q; theta) = phi(q) . theta``, so the
derivative with respect to the parameters is the basis vector ``phi(q)``. Each
model evaluates on arrays of flows (and parameters with a leading runs axis),
so the single filter, the batched filter, the plants and the Fisher
information share this one copy of each model:

===================  ==================================  ===========================
name                 F(q)                                parameters
===================  ==================================  ===========================
``linear``           Fa * q          (section 5.1)       (Fa,)
``affine``           Fa1 * q + Fa2   (chapter 4)         (Fa1, Fa2)
``quadratic``        Fa1 * q^2 + Fa2 (chapter 4)         (Fa1, Fa2)
``full_quadratic``   Fa1 q^2 + Fa2 q + Fa3 (section 5.1) (Fa1, Fa2, Fa3)
``piecewise``        linear interpolation of node values (F_0 .. F_m) at given
                     breakpoints (section 4.3); extrapolated with the last slope
===================  ==================================  ===========================

Flows are in m^3/s, pressures in Pa.

Scaling
-------
Each model also gives ``scale``: the size of each parameter that contributes
1 bar of friction at the reference flow ``Q_REF`` (1000 l/min). The estimator
uses ``theta / scale`` as its state, so each friction state reads as "bar of
friction at 1000 l/min" and is of order 1-20, like the other states' errors in
their natural units (m, kg/m^3). Without it, F_a ~ 1e7-1e8 sits in one
covariance matrix with h ~ 1e3, a spread of 1e10 in the diagonal.
"""

import numpy as np

from mpdlib import units
from mpdlib.validate import check_real

Q_REF = 1000.0 * units.M3S_PER_LPM
"""Reference flow for parameter scaling, m^3/s (1000 l/min)."""


class FrictionModel:
    """Base class: ``F(q; theta) = phi(q) . theta``.

    Subclasses define ``names``, :meth:`basis` and :meth:`slope`. Every method
    evaluates on arrays: ``q`` of any shape ``(...)`` gives a basis of shape
    ``(..., n)``; ``theta`` of shape ``(n,)`` or ``(..., n)`` (a leading runs
    axis) broadcasts against it. A scalar ``q`` with a 1-D ``theta`` gives a
    Python float from :meth:`value` and :meth:`slope`.
    """

    names = ()

    @property
    def n(self):
        """Number of parameters."""
        return len(self.names)

    def basis(self, q):
        """Basis ``phi(q)``, shape ``q.shape + (n,)``, so that ``F = phi(q) . theta``."""
        raise NotImplementedError

    def value(self, q, theta):
        """Friction pressure ``F(q; theta) = phi(q) . theta`` in Pa."""
        theta = np.asarray(theta, dtype=float)
        phi = self.basis(q)
        if phi.ndim == 1 and theta.ndim == 1:   # one flow, one parameter vector: the common case, fast
            return float(phi @ theta)
        return scalar_or_array(np.einsum("...i,...i->...", phi, theta))

    def grad(self, q, theta=None):
        """Derivative ``dF/dtheta = phi(q)``, shape ``q.shape + (n,)``; independent of ``theta``."""
        return self.basis(q)

    def slope(self, q, theta):
        """Flow derivative ``dF/dq`` at ``q``, Pa per m^3/s."""
        raise NotImplementedError

    @property
    def scale(self):
        """Parameter sizes that give 1 bar of friction at ``Q_REF`` (see module docstring)."""
        b = self.basis(Q_REF)
        s = np.where(np.abs(b) > 0, units.PA_PER_BAR / np.where(b == 0, 1.0, b), units.PA_PER_BAR)
        return s

    def from_linear(self, F_a):
        """Parameters that reproduce the linear friction ``F_a * q`` at ``Q_REF`` (value and slope)."""
        raise NotImplementedError

    def fit(self, q, F):
        """Least-squares fit of the parameters to samples ``F(q)`` (scipy.linalg.lstsq)."""
        from scipy.linalg import lstsq
        theta, *_ = lstsq(self.basis(np.asarray(q, dtype=float)), np.asarray(F, dtype=float))
        return theta


def scalar_or_array(a):
    """A 0-d result as a Python float, anything else as it is."""
    return float(a) if np.ndim(a) == 0 else a


def _first_parameter(q, theta):
    """``theta[..., 0]`` broadcast to the shape of ``q``: the slope of the models linear in ``q``."""
    t = np.asarray(theta, dtype=float)[..., 0]
    return scalar_or_array(np.broadcast_to(t, np.broadcast_shapes(np.shape(q), t.shape)))


def _stack(*cols):
    """Basis columns (arrays of one shape, or scalars) stacked on a last axis."""
    return np.stack(np.broadcast_arrays(*cols), axis=-1)


class Linear(FrictionModel):
    """``F = Fa q`` (thesis section 5.1)."""

    names = ("Fa",)

    def basis(self, q):
        return np.asarray(q, dtype=float)[..., None]

    def slope(self, q, theta):
        return _first_parameter(q, theta)

    def from_linear(self, F_a):
        return np.array([F_a])


class Affine(FrictionModel):
    """``F = Fa1 q + Fa2`` (thesis chapter 4)."""

    names = ("Fa1", "Fa2")

    def basis(self, q):
        q = np.asarray(q, dtype=float)
        return _stack(q, 1.0)

    def slope(self, q, theta):
        return _first_parameter(q, theta)

    def from_linear(self, F_a):
        return np.array([F_a, 0.0])


class Quadratic(FrictionModel):
    """``F = Fa1 q^2 + Fa2`` (thesis chapter 4): matches value and slope of ``F_a q`` at Q_REF."""

    names = ("Fa1", "Fa2")

    def basis(self, q):
        q = np.asarray(q, dtype=float)
        return _stack(q * q, 1.0)

    def slope(self, q, theta):
        return scalar_or_array(2.0 * np.asarray(theta, dtype=float)[..., 0] * np.asarray(q, dtype=float))

    def from_linear(self, F_a):
        # Fa1 q^2 + Fa2 with slope F_a and value F_a*Q_REF at Q_REF
        a = F_a / (2 * Q_REF)
        return np.array([a, F_a * Q_REF - a * Q_REF ** 2])


class FullQuadratic(FrictionModel):
    """``F = Fa1 q^2 + Fa2 q + Fa3`` (thesis section 5.1, the 5-state filter)."""

    names = ("Fa1", "Fa2", "Fa3")

    def basis(self, q):
        q = np.asarray(q, dtype=float)
        return _stack(q * q, q, 1.0)

    def slope(self, q, theta):
        t = np.asarray(theta, dtype=float)
        return scalar_or_array(2.0 * t[..., 0] * np.asarray(q, dtype=float) + t[..., 1])

    def from_linear(self, F_a):
        return np.array([0.0, F_a, 0.0])


class PiecewiseLinear(FrictionModel):
    """Piecewise-linear friction through node values at given breakpoints (thesis 4.3).

    Parameters
    ----------
    breakpoints : sequence of float
        Strictly increasing, non-negative flows (m^3/s), at least two. ``F`` is
        linear between them and extrapolated with the end slopes outside.
    """

    def __init__(self, breakpoints):
        b = np.asarray(breakpoints, dtype=float)
        if b.ndim != 1 or b.size < 2:
            raise ValueError(f"breakpoints = {breakpoints!r} must hold at least two flows")
        for i, bi in enumerate(b):
            check_real(f"breakpoints[{i}]", float(bi), lo=0.0, unit="m^3/s")
        if np.any(np.diff(b) <= 0):
            raise ValueError(f"breakpoints = {b.tolist()} must be strictly increasing")
        self.breakpoints = b
        self.names = tuple(f"F{i}" for i in range(b.size))

    def _segment(self, q):
        b = self.breakpoints
        return np.clip(np.searchsorted(b, q, side="right") - 1, 0, b.size - 2)

    def basis(self, q):
        b = self.breakpoints
        q = np.asarray(q, dtype=float)
        j = self._segment(q)
        w = (q - b[j]) / (b[j + 1] - b[j])
        phi = np.zeros(q.shape + (b.size,))
        np.put_along_axis(phi, j[..., None], (1.0 - w)[..., None], axis=-1)
        np.put_along_axis(phi, j[..., None] + 1, w[..., None], axis=-1)
        return phi

    def slope(self, q, theta):
        b, t = self.breakpoints, np.asarray(theta, dtype=float)
        j = self._segment(np.asarray(q, dtype=float))
        shape = np.broadcast_shapes(j.shape, t.shape[:-1])
        tt = np.broadcast_to(t, shape + t.shape[-1:])
        jj = np.broadcast_to(j, shape)[..., None]
        rise = np.take_along_axis(tt, jj + 1, -1)[..., 0] - np.take_along_axis(tt, jj, -1)[..., 0]
        return scalar_or_array(rise / (b[j + 1] - b[j]))

    @property
    def scale(self):
        # each node value is a pressure: scale it in bar
        return np.full(self.n, units.PA_PER_BAR)

    def from_linear(self, F_a):
        return F_a * self.breakpoints


class WithBias(FrictionModel):
    """A friction model with a model-error state: ``F = F_base(q; theta) + b``.

    ``b`` (Pa) is the part of the BHP that eqs 3.4/3.7 with the base friction
    cannot explain: the friction's error at the present flow, the transient
    hydraulics of a ramp, the density and temperature the model leaves out.
    It enters only the BHP (the friction term of eq. 3.4/3.7), never p_out. The
    filter carries it as a random walk whose intensity is identified from the
    innovations (:mod:`mpdlib.studies.tuning`), so that the filter's BHP
    covariance includes the model's error. Its basis function is 1 and its
    scale 1 bar, so its state reads in bar.

    Parameters
    ----------
    base : FrictionModel
    """

    def __init__(self, base):
        if isinstance(base, WithBias):
            raise ValueError("base is already a WithBias model; one model-error state is enough")
        self.base = base
        self.names = tuple(base.names) + ("b",)
        if hasattr(base, "breakpoints"):
            self.breakpoints = base.breakpoints

    @property
    def bias_index(self):
        """Index of ``b`` among the friction parameters (the last)."""
        return self.n - 1

    def basis(self, q):
        phi = self.base.basis(q)
        return np.concatenate([phi, np.ones(phi.shape[:-1] + (1,))], axis=-1)

    def slope(self, q, theta):
        return self.base.slope(q, np.asarray(theta, dtype=float)[..., :-1])

    @property
    def scale(self):
        return np.r_[self.base.scale, units.PA_PER_BAR]

    def from_linear(self, F_a):
        return np.r_[self.base.from_linear(F_a), 0.0]

    def fit(self, q, F):
        """The base model's least-squares fit, with ``b = 0`` (the fit is the model; ``b`` is its error)."""
        return np.r_[self.base.fit(q, F), 0.0]
