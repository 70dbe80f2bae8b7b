# A shallower-water AGR well with a shallow casing shoe and a lighter mud given by Fann readings.
name: shallow-water
description: >-
  An AGR well in 700 m of water (subsea pump at the seabed), 4500 m deep with the casing shoe
  at 2500 m, drilled with a lighter water-based mud (1450 kg/m³) described by its Fann
  viscometer readings. The thesis's levels (2120 m of mud and more above the pump) would not
  fit in this 700 m riser, so the file gives its own. With a much lower hydrostatic BHP the
  friction is a larger share of it than in the thesis's AGR well.
source: >-
  Depths typical of an upper-slope dual-gradient application (riserless mud recovery and
  subsea pumping are used from a few hundred metres of water). Fann readings typical of a
  water-based mud of this weight (r600/r300/r200/r100/r6/r3 = 60/38/30/21/7/6), turned into
  Herschel–Bulkley parameters by the API RP 13D formulas (mpdlib.wells.fann). Bulk modulus and
  thermal expansion: water-based mud, REFERENCE section 2. Everything not listed is the
  thesis's well.
system: agr
pump_depth_m: 700.0
total_depth_m: 4500.0
casing_shoe_m: 2500.0
mud_density_kgm3: 1450.0
mud_fann: {r600: 60, r300: 38, r200: 30, r100: 21, r6: 7, r3: 6}
mud_bulk_modulus_pa: 2.2e+9
mud_expansion_per_k: 4.0e-4
mud_surface_depth_m: 20.0
