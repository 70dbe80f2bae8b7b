"""Allocation of the controller's net extraction between the pumps (thesis chapter 8).

AGR has one handle, the extraction pump: ``q_out = n``. ORS has two, the
extraction pump and the fill pump; the controller acts on the *net*
extraction ``n = q_out - q_f``, and the split runs one pump at a time, so the
two never work against each other:

* ``n >= 0``: the extraction pump runs at ``n``, the fill pump stands still;
* ``n < 0``: the extraction pump stands still, the fill pump runs at ``-n``.

The range of ``n`` is therefore ``[0, q_max]`` (AGR) and ``[-q_max, q_max]`` (ORS).
"""

from mpdlib.params import check_system


def net_range(system, q_max):
    """The range ``(n_min, n_max)`` of the net extraction, m^3/s."""
    return (0.0 if check_system(system) == "agr" else -q_max), q_max


def split(system, n):
    """The net extraction ``n`` (m^3/s) as pump commands ``(q_out, q_fill)``."""
    if check_system(system) == "agr":
        return n, 0.0
    return (n, 0.0) if n >= 0 else (0.0, -n)
