"""The registry: the one place where a name in a study's parameters picks a component.

==================  ============================================================
parameter           names -> component
==================  ============================================================
``friction``        :data:`FRICTION_MODELS`: the friction family of chapter 4
``design_model``    :data:`DESIGN_MODELS`: the estimator's design model
``estimator_kind``  :data:`ESTIMATORS`: the filter class (the switched bank is built
                    from filters of the ``"ekf"`` class)
``plant``           :data:`PLANTS`: the truth the study runs against
a sweep's study     :data:`STUDIES`: the preset a parameter sweep runs
==================  ============================================================

Components are imported only when they are built, so a chapter that runs the
design plant does not import the high-fidelity well (and re-runs only when what
it imports changes). Everywhere else, components are passed as objects.
"""

import importlib

from mpdlib.validate import check_choice

FRICTION_MODELS = {
    "linear": "mpdlib.model.friction:Linear",
    "affine": "mpdlib.model.friction:Affine",
    "quadratic": "mpdlib.model.friction:Quadratic",
    "full_quadratic": "mpdlib.model.friction:FullQuadratic",
    "piecewise": "mpdlib.model.friction:PiecewiseLinear",
}
"""Friction models by name (thesis chapter 4); ``piecewise`` takes its breakpoints."""

DESIGN_MODELS = {
    "incompressible": "mpdlib.model.simplified:SimplifiedModel",
    "compressible": "mpdlib.model.compressible:CompressibleModel",
}
"""Design models by name: eqs 3.2-3.7, or the compressible model of assignment item 2."""

ESTIMATORS = {
    "ekf": "mpdlib.estimation.ekf:AugmentedEKF",
    "ukf": "mpdlib.estimation.ukf:AugmentedUKF",
    "switched": "mpdlib.estimation.ekf:AugmentedEKF",
}
"""Filter classes by name; ``switched`` is a :class:`~mpdlib.estimation.switched.SwitchedEKF` of these."""

PLANTS = {
    "design": "mpdlib.plant.design:DesignPlant",
    "wellsim": "mpdlib.plant.wellsim.plant:WellSimPlant",
}
"""Plants by name: the design model as the truth (chapter 6), or the high-fidelity well (chapter 7)."""


STUDIES = {
    "estimation": ("mpdlib.studies.estimation:run_study", "mpdlib.studies.estimation:StudyConfig"),
    "control": ("mpdlib.studies.control:run_control", "mpdlib.studies.control:ControlConfig"),
}
"""The study presets a sweep (:mod:`mpdlib.studies.sweep`) knows by name: ``(run function, schema)``."""


def load(path):
    """The object ``"module:attr"`` names (imported on first use)."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def resolve(table, kind, name):
    """The class registered under ``name`` in ``table`` (a :class:`ValueError` names the choices)."""
    check_choice(kind, name, tuple(table))
    return load(table[name])


def make_friction(name, breakpoints=None):
    """Build a friction model by name; ``breakpoints`` (m^3/s) only for ``"piecewise"``."""
    cls = resolve(FRICTION_MODELS, "friction", name)
    if name == "piecewise":
        if breakpoints is None:
            raise ValueError("friction = 'piecewise' needs breakpoints (flows in m^3/s)")
        return cls(breakpoints)
    if breakpoints is not None:
        raise ValueError(f"breakpoints are only used by friction = 'piecewise', not {name!r}")
    return cls()
