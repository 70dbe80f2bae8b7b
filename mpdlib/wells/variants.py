"""Variants of a well's physics for sensitivity runs: well-file fields changed one at a time.

Each variant is ``(key, label, overrides)``, the overrides being well-file fields
(:class:`~mpdlib.wells.spec.WellSpec`), so the same variant runs through a well file,
``well_overrides`` or ``make chapter ... P="well.<field>=..."``. The well-model chapter
(:func:`mpdlib.analysis.verification.pumpstop.trapped_sensitivity`) and the connection
chapter (:func:`mpdlib.studies.controlchapter.sensitivity_plan`) use these.
"""

PHYSICS_VARIANTS = (("q_eps_025", "q_ε = 0.25 l/min", {"sim_q_eps_lpm": 0.25}),
                    ("q_eps_4", "q_ε = 4 l/min", {"sim_q_eps_lpm": 4.0}),
                    ("gel_2", "gel strength 2 τ_y (build-up 60 s)", {"mud_gel_ratio": 2.0, "mud_gel_time_s": 60.0}),
                    ("api", "API RP 13D laminar law", {"sim_laminar_law": "api"}))
"""The smoothing width, the gel and the laminar law: what the trapped pressure could hang on."""

NO_DSV = ("no_dsv", "no drill-string valve", {"string_valve": "none"})
"""The string without a drill-string valve (it U-tubes at rest)."""
