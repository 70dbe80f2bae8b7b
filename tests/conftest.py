"""Shared helpers for the mpdlib core tests (models, friction, estimator, delayed, runner)."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))   # for tests/textbook_ekf.py

from mpdlib import units  # noqa: E402
from mpdlib.registry import make_friction  # noqa: E402

EPS = np.finfo(float).eps

# Piecewise breakpoints used throughout (m^3/s): 0, 300, 800, 1400 l/min.
PWL_BREAKPOINTS = units.lpm_to_m3s(np.array([0.0, 300.0, 800.0, 1400.0]))

FRICTIONS = ["linear", "affine", "quadratic", "full_quadratic", "piecewise"]


def friction_by_name(name):
    return make_friction(name, PWL_BREAKPOINTS if name == "piecewise" else None)


def central_fd(fun, x, steps):
    """Central finite-difference Jacobian of ``fun`` (R^n -> R^m) at ``x``.

    Returns ``(J, tol)``: the difference quotient and, per entry, a bound on its
    rounding error, ``100 eps (|f(x+)| + |f(x-)|) / (2 step_j)``. The functions
    differentiated here are affine or bilinear in each coordinate, so the central
    difference has no truncation error and only rounding is left.
    """
    x = np.asarray(x, float)
    f0 = np.atleast_1d(fun(x))
    J = np.zeros((f0.size, x.size))
    tol = np.zeros_like(J)
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = steps[j]
        fp, fm = np.atleast_1d(fun(x + e)), np.atleast_1d(fun(x - e))
        J[:, j] = (fp - fm) / (2 * steps[j])
        tol[:, j] = 100 * EPS * (np.abs(fp) + np.abs(fm)) / (2 * steps[j])
    return J, tol


def assert_jacobian(J, J_fd, tol, rtol=1e-7):
    """|J - J_fd| <= rounding bound + rtol |J| entrywise, with a readable failure."""
    J, J_fd = np.atleast_2d(J), np.atleast_2d(J_fd)
    assert J.shape == J_fd.shape
    bad = np.abs(J - J_fd) > tol + rtol * np.abs(J_fd)
    assert not bad.any(), f"Jacobian mismatch at {np.argwhere(bad).tolist()}:\nanalytic\n{J}\nfinite diff\n{J_fd}"


def assert_banded_jacobian(hyd, x, args, rtol=2e-3):
    """The well's banded Jacobian (LAPACK storage, kl = ku = 1) equals the central differences of its residual.

    ``hyd._residual_jacobian(x, *args)``; column by column with ``rtol`` and an absolute floor of 1e-6 of the
    column's largest entry (the friction's weak density slope is left out of the Jacobian).
    """
    R, ab, s = hyd._residual_jacobian(x, *args)
    N = hyd.N
    J = np.zeros((N, N))
    for j in range(N):
        for i in range(max(0, j - 1), min(N, j + 2)):
            J[i, j] = ab[2 + i - j, j]
    for j in range(N):
        dx = 1e-6 * max(abs(x[j]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[j] += dx
        xm[j] -= dx
        col = (hyd._residual_jacobian(xp, *args)[0] - hyd._residual_jacobian(xm, *args)[0]) / (2 * dx)
        bad = ~np.isclose(J[:, j], col, rtol=rtol, atol=1e-6 * np.max(np.abs(col)) + 1e-9)
        assert not bad.any(), (j, np.flatnonzero(bad), J[bad, j], col[bad])
    return s


def rel_err_vec(a, b, ref=None):
    """max_i |a_i - b_i| / ref_i, with ref_i = |b_i| unless given (for entries that may be 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ref = np.abs(b) if ref is None else np.asarray(ref, float)
    return float(np.max(np.abs(a - b) / np.maximum(ref, 1e-300)))


def rel_err_cov(Pa, Pb):
    """Covariance difference normalised by the standard deviations: max |dP_ij| / sqrt(P_ii P_jj)."""
    Pa, Pb = np.asarray(Pa, float), np.asarray(Pb, float)
    s = np.sqrt(np.diag(Pb))
    return float(np.max(np.abs(Pa - Pb) / np.outer(s, s)))


@pytest.fixture
def rng():
    return np.random.default_rng(20090601)
