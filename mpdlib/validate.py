"""Input validation with messages that name the parameter, its value and the allowed range.

Bad input is refused here, at the boundary, with a :class:`ValueError`; it is
never clamped silently and never allowed to crash deep inside numpy.
"""

import math
from numbers import Integral, Real


def _fmt(x):
    return f"{x:g}" if isinstance(x, float) else repr(x)


def check_real(name, value, lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
    """Return ``value`` as a float after checking that it is a finite real in range.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : object
        The value to check.
    lo, hi : float, optional
        Bounds of the allowed range (``None`` for unbounded).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    unit : str
        Unit shown in the message.

    Raises
    ------
    ValueError
        If the value is not a finite real number inside the range.
    """
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    rng = f"{lb}{'-inf' if lo is None else _fmt(lo)}, {'inf' if hi is None else _fmt(hi)}{rb}"
    u = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f"{name} = {value!r} is not a real number; allowed range {rng}{u}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {_fmt(v)} is not finite; allowed range {rng}{u}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{name} = {_fmt(v)}{u} is out of range; allowed range {rng}{u}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{name} = {_fmt(v)}{u} is out of range; allowed range {rng}{u}")
    return v


def check_positive(name, value, unit=""):
    """Return ``value`` as a float after checking it is finite and strictly positive."""
    return check_real(name, value, lo=0.0, lo_open=True, unit=unit)


def check_choice(name, value, choices):
    """Check that ``value`` is one of ``choices`` and return it."""
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not allowed; choose one of {sorted(choices)}")
    return value


def check_int(name, value, lo=None, hi=None):
    """Return ``value`` as an int after checking it is an integer in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        if (not isinstance(value, bool) and isinstance(value, Real) and math.isfinite(float(value))
                and float(value).is_integer()):
            value = int(value)
        else:
            raise ValueError(f"{name} = {value!r} is not an integer; allowed range "
                             f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
    value = int(value)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ValueError(f"{name} = {value} is out of range; allowed range "
                         f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
    return value


def reject_unknown(kind, given, known):
    """Raise if ``given`` (an iterable of names) contains names not in ``known``."""
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ValueError(f"unknown {kind} name(s) {unknown}; known names are {sorted(known)}")
