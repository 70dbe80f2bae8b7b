"""Steady chapters that compare the two systems of one well (pressure drop, friction).

:class:`BothSystems` is mixed into a chapter schema that declares the fields
``well``, ``well_overrides``, ``h_agr_m`` and ``h_ors_m`` (use :data:`WELL_FIELDS`).
It loads the well, refuses a well file with only one system, and resolves a level
left at None to the well's :meth:`~mpdlib.wells.WellSpec.reference_level`.
"""

from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.schema import field_of, param
from mpdlib.wells import load_well


def well_fields():
    """The four fields, in the order the parameter cell shows them (declare them in the chapter's schema)."""
    return (field_of(StudyConfig, "well"), field_of(StudyConfig, "well_overrides"),
            param(None, "AGR riser mud level (None: the well's; thesis: 2120 m, table 6.2)", "m", lo=0.0,
                  lo_open=True, kind="float"),
            param(None, "ORS riser mud level (None: the well's; thesis: 2020 m, table 6.3)", "m", lo=0.0,
                  lo_open=True, kind="float"))


class BothSystems:
    """Methods of a chapter on both systems of one well (no fields of its own)."""

    def check(self):
        spec = self.spec()
        if spec.system is not None:
            raise ValueError(f"well = {self.well!r} has the one system {spec.system!r}: this chapter compares "
                             f"seawater (AGR) and air (ORS) above the mud; choose a well file with both")

    def spec(self):
        """The chapter's well (with its overrides)."""
        return load_well(self.well, self.well_overrides)

    def level(self, system):
        """The riser level of ``system`` (m): the parameter, else the well's reference level."""
        h = self.h_agr_m if system == "agr" else self.h_ors_m
        return self.spec().reference_level(system) if h is None else h

    def resolved(self):
        """The parameters with the levels the chapter used (for its parameter box and metrics file)."""
        return {**self.asdict(), "h_agr_m": self.level("agr"), "h_ors_m": self.level("ors")}
