"""Loading a well: a shipped name or a YAML file, with dotted overrides of single fields.

    from mpdlib.wells import load_well
    well = load_well("thesis")                                   # shipped: mpdlib/wells/thesis.yml
    well = load_well("my.yml", {"total_depth_m": 6000.0})        # a file, one field changed

A file may hold every field of :class:`~mpdlib.wells.spec.WellSpec`; a missing
field takes its stated default (the thesis's well). An unknown field, a bad
value or a well that is not one well (a casing shoe below the bit, a mud level
above the rig) is refused with a :class:`ValueError` that names the file, the
field, the value and the allowed range.
"""

import functools
import json
import re
from pathlib import Path

import yaml

from mpdlib.validate import reject_unknown
from mpdlib.wells.spec import FIELDS, WellSpec

WELLS_DIR = Path(__file__).resolve().parent
"""Where the shipped well files live."""


def shipped():
    """The names of the shipped wells (``mpdlib/wells/<name>.yml``)."""
    return tuple(sorted(p.stem for p in WELLS_DIR.glob("*.yml")))


def _path(name):
    p = Path(str(name))
    if p.suffix in (".yml", ".yaml") or p.exists():
        return p
    if str(name) in shipped():
        return WELLS_DIR / f"{name}.yml"
    raise ValueError(f"well = {name!r} is neither a shipped well {list(shipped())} nor a YAML file")


def read_file(path):
    """The mapping in a well file (every key checked against the fields)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"well file {path}: not found") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"well file {path}: not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"well file {path}: expected a mapping of field: value, got {type(data).__name__}")
    try:
        reject_unknown("well field", data, FIELDS)
    except ValueError as exc:
        raise ValueError(f"well file {path}: {exc}") from None
    return {k: _number(v) for k, v in data.items()}


_FLOAT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+$")


def _number(v):
    """YAML 1.1 reads ``2.2e9`` (no dot before the exponent's digits, no sign) as text: read it as the number."""
    if isinstance(v, str) and _FLOAT.match(v.strip()):
        return float(v)
    if isinstance(v, dict):
        return {k: _number(x) for k, x in v.items()}
    return v


@functools.lru_cache(maxsize=64)
def _load(path_text, overrides_json):
    path = Path(path_text)
    data = read_file(path)
    overrides = json.loads(overrides_json)
    try:
        reject_unknown("well field", overrides, FIELDS)
    except ValueError as exc:
        raise ValueError(f"well overrides for {path}: {exc}") from None
    data = {**data, **overrides}
    where = f"well file {path}" + (f" with overrides {overrides}" if overrides else "")
    try:
        return WellSpec(**data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_well(well="thesis", overrides=None):
    """The well named ``well`` (a shipped name or a path), with ``overrides`` ``{field: value}`` applied.

    A :class:`~mpdlib.wells.spec.WellSpec` passed as ``well`` is returned (with the
    overrides applied). Results are cached: loading the same well twice gives the
    same object.
    """
    overrides = dict(overrides or {})
    if isinstance(well, WellSpec):
        if not overrides:
            return well
        reject_unknown("well field", overrides, FIELDS)
        return well.replace(**overrides)
    path = _path(well).resolve()
    return _load(str(path), json.dumps(overrides, sort_keys=True, default=str))


def split_dotted(params, prefix="well."):
    """``{"well.total_depth_m": 6000, "seed": 2}`` -> ``({"seed": 2}, {"total_depth_m": 6000})``."""
    plain = {k: v for k, v in params.items() if not k.startswith(prefix)}
    dotted = {k[len(prefix):]: v for k, v in params.items() if k.startswith(prefix)}
    return plain, dotted
