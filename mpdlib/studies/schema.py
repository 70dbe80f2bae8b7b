"""Parameter schemas: the one place where a study's parameters are named, defaulted, ranged and documented.

A schema is a frozen dataclass whose fields are declared with :func:`param`. The
field's metadata carries its unit, allowed range or choices, a one-line doc and,
when the parameter only matters for some set-ups, the condition under which it
is used. From that one declaration follow:

* validation (:meth:`Schema.from_params`): unknown names are refused, every
  value is checked against its type and range with a :class:`ValueError` that
  names the parameter, its value and the allowed range, and a parameter set to
  something other than its default where the chosen set-up would ignore it is
  refused with the reason (e.g. ``rho_true_kgm3`` with ``plant = "wellsim"``);
* the notebook's ``parameters`` cell (:func:`parameters_cell`), which
  ``tools/parameter_cells.py`` writes into the chapters and a test keeps equal to
  the schema;
* the names ``make chapter`` accepts (those of the parameters cell).

Cross-field rules that cannot be declared per field live in the schema's
``check`` method.
"""

import dataclasses
import math
from dataclasses import MISSING, dataclass, fields
from numbers import Integral, Real

from mpdlib.validate import check_choice, check_int, check_real, reject_unknown

KINDS = ("float", "int", "bool", "str", "floats", "names", "windows", "per_system", "any")


def param(default, doc, unit="", lo=None, hi=None, lo_open=False, hi_open=False, choices=None, kind=None,
          optional=None, used_if=None, why=""):
    """A schema field.

    Parameters
    ----------
    default : object
        Default value (a list default is copied for each instance).
    doc : str
        One line for the parameters cell and the error messages.
    unit : str
        Edge unit (``"s"``, ``"bar"``, ``"l/min"``, ...).
    lo, hi, lo_open, hi_open : float, bool
        Allowed range of a number, or of every entry of a list of numbers.
    choices : tuple, optional
        Allowed values of a string.
    kind : {"float", "int", "bool", "str", "floats", "names", "windows", "per_system", "any"}, optional
        Inferred from the default when not given (``None`` defaults and lists of
        names, ``"names"``: a list of strings from ``choices``, need it).
        ``"per_system"``: one number, or a mapping ``{"agr": x, "ors": y}``, each in range.
    optional : bool, optional
        Whether ``None`` is allowed; default: when the default is ``None``.
    used_if : dict, optional
        ``{other_field: allowed values}``: the parameter is used only when every
        other field has one of its values; set otherwise it is refused.
    why : str
        Why it is ignored otherwise (added to the refusal).
    """
    if kind is None:
        kind = _infer(default)
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: allowed {KINDS}")
    meta = {"doc": doc, "unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
            "choices": None if choices is None else tuple(choices), "kind": kind,
            "optional": default is None if optional is None else optional,
            "used_if": {k: tuple(v) for k, v in (used_if or {}).items()}, "why": why}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def field_of(schema, name):
    """A copy of ``schema``'s field ``name`` (default, doc, unit, range) for another schema: one definition."""
    f = next((f for f in fields(schema) if f.name == name), None)
    if f is None:
        raise ValueError(f"{schema.__name__} has no field {name!r}")
    if f.default is MISSING:
        return dataclasses.field(default_factory=f.default_factory, metadata=f.metadata)
    return dataclasses.field(default=f.default, metadata=f.metadata)


def _infer(default):
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, Integral):
        return "int"
    if isinstance(default, Real):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, list):
        return "windows" if default and isinstance(default[0], (list, tuple)) else "floats"
    raise ValueError(f"cannot infer the kind of default {default!r}; give kind=")


def _range(m):
    lo, hi = m["lo"], m["hi"]
    lb, rb = ("(" if m["lo_open"] else "["), (")" if m["hi_open"] else "]")
    return f"{lb}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{rb}"


def _range_note(m):
    """The allowed range in a parameters-cell comment: ``> 0``, ``≥ 1``, ``≤ 5``, or ``(0, 60]``."""
    lo, hi = m["lo"], m["hi"]
    if lo is not None and hi is not None:
        return _range(m)
    if lo is not None:
        return f"{'>' if m['lo_open'] else '≥'} {lo:g}"
    return f"{'<' if m['hi_open'] else '≤'} {hi:g}"


def _check_value(name, v, m):
    """``v`` checked and normalised against the field metadata ``m``."""
    if v is None:
        if m["optional"]:
            return None
        raise ValueError(f"{name} = None is not allowed; {m['doc']}")
    kind, unit = m["kind"], m["unit"]
    rng = dict(lo=m["lo"], hi=m["hi"], lo_open=m["lo_open"], hi_open=m["hi_open"], unit=unit)
    if kind == "float":
        return check_real(name, v, **rng)
    if kind == "int":
        return check_int(name, v, lo=m["lo"], hi=m["hi"])
    if kind == "bool":
        if not isinstance(v, bool):
            raise ValueError(f"{name} = {v!r} must be True or False")
        return v
    if kind == "str":
        if m["choices"] is not None:
            return check_choice(name, v, m["choices"])
        if not isinstance(v, str):
            raise ValueError(f"{name} = {v!r} must be a string")
        return v
    if kind == "floats":
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise ValueError(f"{name} = {v!r} must be a list of numbers in {_range(m)} {unit}".rstrip())
        return [check_real(f"{name}[{i}]", x, **rng) for i, x in enumerate(v)]
    if kind == "names":
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise ValueError(f"{name} = {v!r} must be a list of names from {list(m['choices'] or ())}")
        return [check_choice(f"{name}[{i}]", x, m["choices"]) for i, x in enumerate(v)]
    if kind == "per_system":
        if isinstance(v, dict):
            unknown = sorted(set(v) - {"agr", "ors"})
            if unknown or not v:
                raise ValueError(f"{name} = {v!r}: a per-system value needs the keys agr and/or ors, not {unknown}")
            return {s: check_real(f"{name}.{s}", x, **rng) for s, x in v.items()}
        return check_real(name, v, **rng)
    if kind == "windows":
        from mpdlib.sensors.telemetry import check_windows
        return [list(w) for w in check_windows(name, v)]
    return v


@dataclass(frozen=True)
class Schema:
    """Base of every parameter schema (see the module docstring).

    Subclasses are frozen dataclasses whose fields come from :func:`param`;
    they may define ``check(self)`` for rules between fields.
    """

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _check_value(f.name, getattr(self, f.name), f.metadata))
        self.check()

    def check(self):
        """Rules between fields (none by default)."""

    @classmethod
    def from_params(cls, **params):
        """Build from keyword parameters: unknown names and parameters this set-up ignores are refused."""
        reject_unknown(f"{cls.kind_name()} parameter", params, [f.name for f in fields(cls)])
        cfg = cls(**params)
        cfg.refuse_ignored(params)
        return cfg

    @classmethod
    def from_namespace(cls, namespace):
        """Build from a notebook's globals: every field's value is read from ``namespace``."""
        return cls.from_params(**{f.name: namespace[f.name] for f in fields(cls)})

    @classmethod
    def kind_name(cls):
        return getattr(cls, "KIND", cls.__name__)

    @classmethod
    def defaults(cls):
        """``{name: default}`` of every field."""
        return {f.name: (f.default_factory() if f.default is MISSING else f.default) for f in fields(cls)}

    def refuse_ignored(self, given):
        """Refuse a parameter in ``given`` that differs from its default where this set-up does not use it."""
        defaults = self.defaults()
        for f in fields(self):
            cond = f.metadata.get("used_if") or {}
            if f.name not in given or _same(getattr(self, f.name), defaults[f.name]):
                continue
            for other, allowed in cond.items():
                if getattr(self, other) not in allowed:
                    why = f" ({f.metadata['why']})" if f.metadata.get("why") else ""
                    v = getattr(self, f.name)
                    raise ValueError(
                        f"{f.name} = {f'{v:g}' if isinstance(v, float) else repr(v)} is ignored with "
                        f"{other} = {getattr(self, other)!r}"
                        f"{why}; it is used only with {other} in {list(allowed)}: leave it at its default "
                        f"{defaults[f.name]!r}")

    def asdict(self):
        """The parameters as a plain dict (lists copied)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), list) else v) for f in fields(self)}

    def used(self):
        """The parameters this set-up uses: :meth:`asdict` without those whose ``used_if`` does not hold."""
        d = self.asdict()
        for f in fields(self):
            if any(getattr(self, o) not in allowed for o, allowed in (f.metadata.get("used_if") or {}).items()):
                d.pop(f.name)
        return d

    def replace(self, **kw):
        """A copy with some parameters replaced (validated again; unknown names refused)."""
        reject_unknown(f"{self.kind_name()} parameter", kw, [f.name for f in fields(self)])
        return type(self)(**{**self.asdict(), **kw})


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# --------------------------------------------------------------------------- the parameters cell
CELL_HEADER = "# generated from {path} by tools/parameter_cells.py: edit the schema, not this cell"
RESERVED = (("chapter_id", '"scratch"', "set by tools/run_chapter.py"),
            ("out_dir", '"."', "where the chapter writes <chapter_id>.results.csv and .metrics.json"),
            ("thesis_text", '""', "what the thesis did here: the studies entry's 'thesis:' text"))
"""Names tools/run_chapter.py sets for every chapter; they come first in every parameters cell."""


def parameters_cell(cls, comment_col=28):
    """The source of a notebook's ``parameters`` cell for schema ``cls`` (every field, default and doc)."""
    path = f"{cls.__module__}.{cls.__qualname__}"
    lines = [CELL_HEADER.format(path=path)]
    rows = [(n, v, d) for n, v, d in RESERVED]
    for f in fields(cls):
        m = f.metadata
        default = f.default_factory() if f.default is MISSING else f.default
        note = m["doc"]
        extra = []
        if m["unit"]:
            extra.append(m["unit"])
        if m["choices"] and m["kind"] == "names":
            extra.append("any of " + ", ".join(map(str, m["choices"])))
        elif m["choices"]:
            extra.append(" | ".join(map(str, m["choices"])))
        elif m["kind"] in ("float", "int", "floats") and (m["lo"] is not None or m["hi"] is not None):
            extra.append(_range_note(m))
        if extra:
            note += " — " + ", ".join(extra)
        rows.append((f.name, repr(default), note))
    for name, value, note in rows:
        code = f"{name} = {value}"
        lines.append(f"{code:<{comment_col - 1}} # {note}" if len(code) < comment_col - 1 else f"{code}  # {note}")
    return "\n".join(lines)


def schema_of_cell(source):
    """The schema class named in a parameters cell's first line (see :data:`CELL_HEADER`), or None."""
    import importlib
    import re
    first = source.strip().splitlines()[0] if source.strip() else ""
    m = re.match(r"# generated from ([\w.]+) by tools/parameter_cells\.py", first)
    if not m:
        return None
    mod, _, name = m.group(1).rpartition(".")
    return getattr(importlib.import_module(mod), name)
