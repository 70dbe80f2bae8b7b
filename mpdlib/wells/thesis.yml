# The thesis's well (tables 6.1-6.3 and 7.1), as every chapter of the book has used it.
# Every value here is also the default of a well file's field; tests/test_wells.py checks
# that this file gives exactly the library's thesis objects.
name: thesis
description: >-
  The 9220 m deep-water dual-gradient well of the thesis, run with both systems (AGR with
  seawater above the mud, ORS with air and a fill pump). The thesis gives the pump depth,
  well depth, riser area and pump limit; the rest of the geometry is our choice, typical of a
  deep-water well drilled with a large hole, which keeps the annulus friction as low as the
  thesis's F_a.
source: >-
  Thesis tables 6.1 and 7.1; geometry beyond them: mpdlib.plant.wellsim.geometry. The two muds
  are the calibrated sets of mpdlib.plant.wellsim.fluid: K and the pit density were fitted
  (mpdlib.plant.wellsim.calibration) so that the BHP at 1000 l/min is 1670 bar and the friction
  seen in the BHP equals F_a of tables 6.2/6.3. That calibration is a step of this well only.
pump_depth_m: 2150.0
total_depth_m: 9220.0
riser_area_m2: 0.652
casing_id_m: 0.3153            # 13 3/8" casing from the wellhead to the shoe
casing_shoe_m: 5500.0
hole_diameter_m: 0.3112        # 12 1/4" open hole
pipe_od_m: 0.1397              # 5 1/2" drill pipe
pipe_id_m: 0.1214
bha_length_m: 200.0            # 8" drill collars
bha_od_m: 0.2032
bha_id_m: 0.0714
nozzle_area_m2: 0.00038        # three 16/32" nozzles
nozzle_cd: 0.95
riser_fluid_density_kgm3: 1000.0
mud_density_kgm3: {agr: 1821.66, ors: 1854.43}
mud_tau_y_pa: {agr: 1.0, ors: 5.0}
mud_k_pasn: {agr: 0.19527, ors: 0.9082}
mud_n: {agr: 0.75, ors: 0.6}
mud_bulk_modulus_pa: {agr: 2.2e9, ors: 1.9e9}      # water-based / oil-based
mud_expansion_per_k: {agr: 4.0e-4, ors: 7.0e-4}
surface_temperature_c: 20.0
seabed_temperature_c: 4.0
geothermal_gradient_k_per_m: 0.03
pump_q_max_lpm: 2000.0
pump_rate_lpm_per_min: 1000.0
# the string side at rest: a drill-string valve (thesis chapter 2), its cracking pressure sized
# to hold the U-tube at the start level; no gel beyond the yield stress
string_valve: dsv
string_top_gas: vacuum
mud_gel_ratio: 1.0
# the riser mud levels h = 2130 m (AGR) and 2040 m (ORS) of our reconstructed truth
mud_surface_depth_m: {agr: 20.0, ors: 110.0}
# the thesis's initial estimates (tables 6.2, 6.3): h = 2120 / 2020 m, rho_a, F_a
estimate_surface_depth_m: {agr: 30.0, ors: 130.0}
estimate_rho_kgm3: {agr: 1850.0, ors: 1880.0}
estimate_fa: {agr: 3.41e7, ors: 1.3e8}
# the design plant's truth (our reconstruction; the thesis does not print it)
truth_rho_kgm3: {agr: 1840.0, ors: 1865.0}
truth_fa: {agr: 4.0e7, ors: 1.1e8}
