# chapter id -> notebook + parameter overrides. The page is book/<id>.ipynb -> <id>.html
# `smoke:` holds the overrides that make a chapter a short smoke run in `make test`.
chapters:
  nominal-agr:
    title: "Nominal AGR: EKF against the design model (thesis 6.1)"
    thesis: >-
      Section 6.1 runs the augmented EKF of section 5.1 against its own design model, with the initial
      estimate of table 6.2 (h = 2120 m, ρ_a = 1850 kg/m³, F_a = 3.41e7) and both pressures measured every
      second. The thesis reports that h and ρ_a come out approximately right, that F_a does not converge at
      normal flows, and that the pressure estimates converge quickly when the pumps are steady.
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, compare: [friction_variants]}
    smoke: {t_end_s: 300.0}
  nominal-ors:
    title: "Nominal ORS with the fill pump (thesis 6.3)"
    thesis: >-
      Section 6.3 runs the same filter on the ORS system (air above the mud, fill pump q_f) with the initial
      estimate of table 6.3 (h = 2020 m, ρ_a = 1880 kg/m³, F_a = 1.3e8). The thesis reports that h and ρ_a
      converge but not exactly, because F_a does not converge, and that the pressure estimates are very close
      to the truth.
    notebook: estimation.md
    after: [nominal-agr]
    parameters: {system: ors, flow_profile: nominal, compare: [friction_variants]}
    smoke: {t_end_s: 300.0}
  high-flow-agr:
    title: "AGR at unphysically high flow (thesis 6.2)"
    thesis: >-
      Section 6.2 repeats section 6.1 with flows far above the 2000 l/min pump limit. The thesis reports that
      only then do all three states, F_a included, converge, because friction is then large against the
      hydrostatic pressure.
    notebook: estimation.md
    after: [nominal-agr]
    parameters: {system: agr, flow_profile: nominal, flow_scale: 20.0, q_max_lpm: 40000.0, compare: [friction_variants]}
    smoke: {t_end_s: 300.0}
  delayed-agr:
    title: "AGR with BHP every 30 s, 30 s late (thesis 6.4)"
    thesis: >-
      Section 6.4 keeps p_out every second by cable but lets BHP arrive by mud pulse only every 30 s and 30 s
      late. The thesis reports BHP corrections at each arrival, h estimated too low and ρ_a too high, zero BHP
      error at steady flow, and no convergence of F_a.
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0, compare: [fusion_modes, friction_variants]}
    smoke: {t_end_s: 300.0}
  well-model:
    title: "The high-fidelity well: equations, calibration, verification"
    notebook: well-model.md
    parameters: {}
    smoke: {t_end_s: 300.0}
  friction:
    title: "Friction of the high-fidelity well and its fits (thesis chapter 4)"
    notebook: friction.md
    parameters: {}
    smoke: {n_flows: 21}
  pressure-drop:
    title: "Pressure drop: simplified model against the high-fidelity well, seawater and air in the riser"
    notebook: pressure-drop.md
    parameters: {}
    smoke: {n_cells: 40}
  continuous-agr:
    title: "AGR against the high-fidelity well, continuous BHP (thesis 7.1)"
    thesis: >-
      Section 7.1 runs the filter against WeMod with both pressures every second (figures 7.1, 7.2). The
      thesis reports that the states do not converge to the true values, that F_a does not converge, that h
      and ρ_a compensate so that the estimated pressures stay close to the measured ones, and that the errors
      in h and ρ_a grow when the flow is ramped to zero.
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, design_model: compressible, flow_profile: nominal}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  continuous-ors:
    title: "ORS against the high-fidelity well, continuous BHP (thesis 7.1)"
    thesis: >-
      Section 7.1 does the same for ORS (figures 7.3, 7.4): great alterations of h and ρ_a at low flow, BHP
      estimate still close to the measurement, "of little practical use" as a state estimate.
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: nominal}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  delayed-wellsim-agr:
    title: "AGR against the high-fidelity well, BHP every 30 s and 30 s late (thesis 7.2.1)"
    thesis: >-
      Section 7.2.1 (figures 7.5, 7.6): BHP every 30 s, 30 s late, against WeMod. The thesis reports
      unsatisfactory results as the flow approaches zero, "great errors in the friction term for flows below
      ca 80 l/min", a BHP estimate that lags the truth during the ramp down, and good estimates at higher
      flows.
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, design_model: compressible, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0, compare: [fusion_modes]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  delayed-wellsim-ors:
    title: "ORS against the high-fidelity well, BHP every 30 s and 30 s late (thesis 7.2.3)"
    thesis: >-
      Section 7.2.3 (figures 7.11, 7.12): the same for ORS; the BHP error is large at low flows and greatest
      when the flow is ramped to zero.
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  piecewise-friction-agr:
    title: "AGR with the fitted piecewise-linear friction held fixed (thesis figure 7.7)"
    thesis: >-
      Section 7.2.1, figure 7.7: the piecewise-linear friction of figure 4.2a is fixed in the filter, which
      then estimates only h and ρ_a. "Unfortunately, this friction model does not give the desired improvement
      for the bottom hole pressure estimate at low flows."
    notebook: estimation.md
    after: [delayed-wellsim-agr]
    parameters: {system: agr, plant: wellsim, design_model: compressible, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 friction: piecewise, pwl_breakpoints_lpm: [0.0, 10.0, 80.0, 400.0, 1000.0, 2000.0],
                 friction_init: fit, fric_std_rel: 0.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  missing-bhp-agr:
    title: "AGR with BHP absent below 400 l/min (thesis figure 7.8)"
    thesis: >-
      Section 7.2.1, figure 7.8: BHP every 30 s and 30 s late, and absent below 400 l/min. BHP is lost after
      1250 s and back at 1500 s; the thesis reports large errors in between, because BHP changes fast at low
      flow while the filter runs on p_out alone.
    notebook: estimation.md
    after: [delayed-wellsim-agr]
    parameters: {system: agr, plant: wellsim, design_model: compressible, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_min_flow_lpm: 400.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  high-flow-wellsim-agr:
    title: "AGR on the higher-flow profile (thesis 7.2.2, figures 7.9-7.10)"
    thesis: >-
      Section 7.2.2 (figures 7.9, 7.10): flows never ramped below 800 l/min. The thesis reports better
      pressure estimates even when the flows change rapidly, but h and ρ_a still not accurate.
    notebook: estimation.md
    after: [delayed-wellsim-agr]
    parameters: {system: agr, plant: wellsim, design_model: compressible, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0, compare: [high_flow]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  high-flow-wellsim-ors:
    title: "ORS on the higher-flow profile (thesis 7.2.3, figures 7.13-7.14)"
    thesis: >-
      Section 7.2.3, figures 7.13 and 7.14: the ORS system on the higher-flow profile; the BHP error is not
      significant, h behaves as anticipated and ρ_a rises through the run.
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0, compare: [high_flow]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  outage-pout-ors:
    title: "ORS with p_out absent 1000-1300 s and 2000-2300 s (thesis figure 7.15)"
    thesis: >-
      Section 7.2.3, figure 7.15: on the higher-flow profile, p_out is absent 1000–1300 s and 2000–2300 s. The
      thesis finds the filter less accurate, and more so than when BHP is absent in the same windows (figure
      7.16): p_out is the more important measurement.
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 pout_outages_s: [[1000.0, 1300.0], [2000.0, 2300.0]], compare: [outage_swap]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40, pout_outages_s: [[100.0, 150.0]]}
  outage-bhp-ors:
    title: "ORS with BHP absent 1000-1300 s and 2000-2300 s (thesis figure 7.16)"
    thesis: >-
      Section 7.2.3, figure 7.16: BHP absent 1000–1300 s and 2000–2300 s on the higher-flow profile; less
      harmful than the p_out outage of figure 7.15.
    notebook: estimation.md
    after: [outage-pout-ors]
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_outages_s: [[1000.0, 1300.0], [2000.0, 2300.0]], compare: [outage_swap]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40, bhp_outages_s: [[100.0, 150.0]]}
  long-outage-ors:
    title: "ORS with BHP absent 1000-2800 s at several flow levels (thesis figure 7.17)"
    thesis: >-
      Section 7.2.3, figure 7.17: BHP absent 1000–2800 s at several flow levels. "The estimated pressure
      deviates by ca 10 bar at low flows into the well, but shows better performance when the flow is higher."
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, design_model: compressible, flow_profile: levels, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_outages_s: [[1000.0, 2800.0]], compare: [high_flow, flow_levels]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40, bhp_outages_s: [[100.0, 250.0]]}
  switched-filters-agr:
    title: "AGR with switched filters, one per band of q_in (thesis 7.3)"
    thesis: >-
      Section 7.3 (figure 7.18): three EKFs, one per band of q_in, switched by the flow, to learn a
      piecewise-linear friction. "This estimation scheme did not give convergence for the friction factor in
      each filter either"; BHP was closer at the ramp to zero, which the thesis puts down to the filters'
      initial friction values.
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 estimator_kind: switched, switch_edges_lpm: [400.0, 1100.0], friction_init: fit, compare: [switched_vs_single]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  compressible-agr:
    title: "AGR with a compressible design model in the filter (assignment item 2)"
    thesis: >-
      Assignment item 2 asks to extend the model with compressibility. The thesis's filter (chapter 5) keeps
      ρ_a constant along the well and lets the bit flow equal the pump flow at every instant; the thesis does
      not report a compressible filter.
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 design_model: compressible, compare: [compressible]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-tracking-agr:
    title: "AGR set-point tracking with PI control on measured and estimated BHP (thesis 8.1)"
    thesis: >-
      Section 8.1 (figures 8.1–8.3): the AGR system with q_in fixed at 1000 l/min and the extraction pump as
      the only handle; the set point goes from 1680 bar down to 1635 bar in −5 bar steps every 1000 s, then up
      to 1670 bar in +5 bar steps, with the PI controller on measured and on estimated BHP. The thesis reports
      slow dynamics and pumps that hit their saturation point, and tracking on estimated BHP that is slower
      but close to tracking on measured BHP.
    notebook: control.md
    parameters: {system: agr, scenario: tracking, mud_rho_ref_kgm3: 1840.0, followable_low_bar: 1670.0,
                 followable_end_bar: 1675.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-tracking-ors:
    title: "ORS set-point tracking with extraction and fill pump (thesis 8.2)"
    thesis: >-
      Section 8.2 (figures 8.4, 8.5): the ORS system, extraction and fill pump manipulated, the same set-point
      staircase with steps every 500 s on measured BHP and every 800 s on estimated BHP.
    notebook: control.md
    parameters: {system: ors, scenario: tracking, step_every_s: 500.0, followable_low_bar: 1655.0,
                 followable_end_bar: 1665.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-connection-ors:
    title: "ORS pipe connection: the thesis's PI, friction feed-forward, a planned connection within ±2.5 bar, and a main-pump trip (thesis 8.2)"
    thesis: >-
      Section 8.2 (figures 8.6–8.8): a pipe connection. q_in ramps from 500 l/min to zero, stays there about
      1000 s and ramps back; the set point is 1660 bar. The thesis reports quite large deviations from the set
      point, more than 10 bar when the main pump ramps back up, because the friction changes fast at low flow
      and vanishes at zero flow; with BHP missing below 400 l/min (about 1650 s without BHP) the estimate is
      off, yet the true deviation is smaller.
    notebook: control.md
    parameters: {system: ors, scenario: connection, feedforward_compare: true, physics_sensitivity: true,
                 plan_compare: true, robustness: true}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-connection-agr:
    title: "AGR pipe connection: the thesis's PI, a planned connection within ±2.5 bar, and a main-pump trip"
    thesis: >-
      Not in the thesis, which runs its connection in the ORS system only (section 8.2). The same connection in
      AGR: q_in ramps from 500 l/min to zero, stays there 1000 s and ramps back, with the set point at 1660 bar
      and the extraction pump as the only handle. With q_in at zero the AGR level can only fall, so the riser
      must be charged before the main pump stops.
    notebook: control.md
    parameters: {system: agr, scenario: connection, mud_rho_ref_kgm3: 1840.0, plan_compare: true, robustness: true}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-summary:
    title: "Control summary: KPIs of every closed-loop run and the thesis's claims"
    notebook: control-summary.md
    parameters: {}
    after: [control-tracking-agr, control-tracking-ors, control-connection-ors, control-connection-agr]
  other-wells:
    title: "Other wells: does the model do better where friction is a larger share of BHP? (thesis 9.2)"
    thesis: >-
      Section 9.2, future work: "test the model against other wells to see if the model will give better
      approximations in wells where the bottom hole pressure alter more when the flow is increased".
    notebook: other-wells.md
    parameters: {}
    smoke: {t_end_s: 600.0, t_id_s: 300.0, wellsim_cells: 30}
  ukf-vs-ekf:
    title: "Unscented against extended Kalman filter (thesis appendix A)"
    notebook: ukf-vs-ekf.md
    parameters: {system: agr}
    smoke: {t_end_s: 300.0, n_seeds: 2, wellsim_cells: 40}
  identifiability:
    title: "Identifiability of the friction: Fisher information and the Cramér–Rao bound"
    notebook: identifiability.md
    parameters: {}
    smoke: {n_amp: 3, n_period: 3, n_seeds: 3, n_fine: 8}
  monte-carlo:
    title: "Monte Carlo: consistency (NEES, NIS), efficiency against the Cramér–Rao bound, spread"
    notebook: monte-carlo.md
    parameters: {}
    smoke: {n_seeds: 20, t_end_s: 600.0}
  consistency-wellsim:
    title: "Consistency against the high-fidelity well: NEES, NIS and ±2σ coverage over 200 seeds"
    notebook: consistency-wellsim.md
    parameters: {}
    smoke: {n_seeds: 5, t_end_s: 400.0, wellsim_cells: 30}
  sensor-faults:
    title: "Sensor faults: NaN, inf, a spike, a stuck p_out, a sign-flipped flow and mis-stamped packets, survived and flagged"
    notebook: sensor-faults.md
    parameters: {}
    smoke: {systems: [agr], t_end_s: 2600.0, wellsim_cells: 30, unguarded: false}
  kick-detection:
    title: "Kick detection: influx in the well, found from p_out and the pumps (thesis 9.2)"
    thesis: >-
      Section 9.2 names influx from the reservoir as future work: it "is not considered in the simulations, and
      this is something that should be investigated". Chapter 2 explains why a dual-gradient riser helps: it is
      "relatively easy to detect for example drilling fluid flowing into the formation or if gas or liquid is
      flowing from the formation ... by monitoring the volume of the riser fluid".
    notebook: kicks.md
    parameters: {event: kick}
    smoke: {systems: [agr], index_lpm_per_bar: [50.0], dp_steady_bar: [5.0], dp_flow_change_bar: [1.2],
            dp_connection_bar: [3.0], seeds: 2, calibration_seeds: 1, validation_seeds: 1, wellsim_cells: 20,
            estimator_run: false}
  loss-detection:
    title: "Loss detection: mud lost to a weak zone, found from p_out and the pumps (thesis 9.2)"
    thesis: >-
      Section 9.2: "loss of fluid from the well is not considered in the simulations, and this is something
      that should be investigated"; chapter 2: a dual-gradient riser makes it "relatively easy to detect for
      example drilling fluid flowing into the formation ... by monitoring the volume of the riser fluid".
    notebook: kicks.md
    parameters: {event: loss}
    smoke: {event: loss, systems: [ors], index_lpm_per_bar: [50.0], dp_steady_bar: [5.0], dp_flow_change_bar: [1.0],
            seeds: 2, calibration_seeds: 1, validation_seeds: 1, wellsim_cells: 20, estimator_run: false}
  claims:
    title: "Claims ledger: the thesis's results against ours"
    notebook: claims.md
    parameters: {}
    smoke: {allow_missing: true}
    after: [nominal-agr, high-flow-agr, nominal-ors, delayed-agr, continuous-agr, continuous-ors, delayed-wellsim-agr,
            delayed-wellsim-ors, piecewise-friction-agr, missing-bhp-agr, high-flow-wellsim-agr, high-flow-wellsim-ors,
            long-outage-ors, outage-pout-ors, switched-filters-agr, control-tracking-agr, control-connection-ors,
            friction, identifiability]

# The sidebar's parts, in reading order (thesis order within each); every chapter once. The `chapters:`
# mapping above keeps the execution order (a chapter's `after:` chapters first).
parts:
  - caption: "Overview"
    chapters: [claims]
  - caption: "Reproduction: the design model (thesis chapter 6)"
    chapters: [nominal-agr, high-flow-agr, nominal-ors, delayed-agr]
  - caption: "Our high-fidelity well (in place of WeMod)"
    chapters: [well-model, friction, pressure-drop]
  - caption: "Reproduction: the high-fidelity well (thesis chapter 7)"
    chapters: [continuous-agr, continuous-ors, delayed-wellsim-agr, delayed-wellsim-ors, piecewise-friction-agr,
               missing-bhp-agr, high-flow-wellsim-agr, high-flow-wellsim-ors, outage-pout-ors, outage-bhp-ors,
               long-outage-ors, switched-filters-agr, compressible-agr]
  - caption: "Control (thesis chapter 8)"
    chapters: [control-tracking-agr, control-tracking-ors, control-connection-ors, control-connection-agr,
               control-summary]
  - caption: "Beyond the thesis"
    chapters: [other-wells, ukf-vs-ekf, identifiability, monte-carlo, consistency-wellsim, sensor-faults,
               kick-detection, loss-detection]
