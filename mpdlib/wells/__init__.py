"""Wells: everything that makes a well, in a file; the thesis's well and others.

A well file is YAML, one ``field: value`` per line, in edge units (the unit is
the field name's suffix). Every field is optional and takes the thesis's
value when missing (:class:`~mpdlib.wells.spec.WellSpec` states each default);
unknown fields are refused. The fields:

* identity: ``name``, ``description``, ``source``, and ``system`` (``agr`` or ``ors``
  for a well with one system; empty for a well that runs both, as the thesis's);
* geometry: ``pump_depth_m`` (h_r), ``total_depth_m`` (d), ``riser_area_m2`` (A),
  ``casing_id_m``, ``casing_shoe_m``, ``hole_diameter_m``, ``pipe_od_m``, ``pipe_id_m``,
  ``bha_length_m``, ``bha_od_m``, ``bha_id_m``, ``nozzle_area_m2``, ``nozzle_cd``;
* fluids: ``riser_fluid_density_kgm3`` (AGR seawater), ``mud_density_kgm3`` (at pit
  conditions), the Herschel–Bulkley rheology ``mud_tau_y_pa``, ``mud_k_pasn``, ``mud_n``
  or the Fann readings ``mud_fann: {r600: .., r300: .., r200: .., r100: .., r6: .., r3: ..}``
  (API RP 13D, :mod:`mpdlib.wells.fann`), its thinning with temperature ``mud_k_temp_per_k``,
  ``mud_tau_y_temp_per_k``, ``mud_bulk_modulus_pa``, ``mud_expansion_per_k``;
* the string side at rest (:mod:`mpdlib.plant.wellsim.stringend`): ``string_valve`` (``dsv`` or
  ``none``), ``dsv_crack_bar`` (empty: sized to hold the U-tube), ``string_top_gas`` (``vacuum``
  or ``air``), the gel ``mud_gel_ratio``, ``mud_gel_time_s``;
* simulator settings: ``sim_q_eps_lpm`` (the viscous friction's linear width at rest),
  ``sim_laminar_law`` (``exact`` or ``api``);
* temperature: ``surface_temperature_c``, ``seabed_temperature_c``, ``seabed_depth_m``
  (default: the pump depth), ``geothermal_gradient_k_per_m``;
* pumps: ``pump_q_max_lpm``, ``pump_rate_lpm_per_min``;
* levels: ``mud_surface_depth_m``, the riser mud surface below the rig (the start
  level, and the design plant's truth);
* optional, only where the well has them from elsewhere (the thesis's tables):
  ``estimate_surface_depth_m``, ``estimate_rho_kgm3``, ``estimate_fa`` (the initial
  estimate) and ``truth_rho_kgm3``, ``truth_fa`` (the design plant's truth). Without
  them they are derived from the well (:mod:`mpdlib.wells.derive`).

Mud fields, the levels and the estimate may hold one value or one per system,
``{agr: ..., ors: ...}``. :func:`load_well` loads a shipped well by name (the
files beside this module: ``thesis``, ``high-friction``, ``shallow-water``) or a
file by path, with overrides of single fields; a study takes ``well`` and
``well_overrides`` (``make chapter CH=... P="well.total_depth_m=6000"``).
"""

from mpdlib.wells.load import load_well, shipped, split_dotted
from mpdlib.wells.spec import FIELDS, WellSpec

__all__ = ["FIELDS", "WellSpec", "load_well", "shipped", "split_dotted"]
