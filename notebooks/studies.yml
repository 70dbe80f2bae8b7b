# chapter id -> notebook + parameter overrides. The page is book/<id>.ipynb -> <id>.html
# `smoke:` holds the overrides that make a chapter a short smoke run in `make test`.
chapters:
  nominal-agr:
    title: "Nominal AGR: EKF against the design model (thesis 6.1)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal}
    smoke: {t_end_s: 300.0}
  nominal-ors:
    title: "Nominal ORS with the fill pump (thesis 6.3)"
    notebook: estimation.md
    parameters: {system: ors, flow_profile: nominal}
    smoke: {t_end_s: 300.0}
  high-flow-agr:
    title: "AGR at unphysically high flow (thesis 6.2)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, flow_scale: 20.0, q_max_lpm: 40000.0}
    smoke: {t_end_s: 300.0}
  delayed-agr:
    title: "AGR with BHP every 30 s, 30 s late (thesis 6.4)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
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
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  continuous-ors:
    title: "ORS against the high-fidelity well, continuous BHP (thesis 7.1)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: nominal}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  delayed-wellsim-agr:
    title: "AGR against the high-fidelity well, BHP every 30 s and 30 s late (thesis 7.2.1)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  delayed-wellsim-ors:
    title: "ORS against the high-fidelity well, BHP every 30 s and 30 s late (thesis 7.2.3)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  piecewise-friction-agr:
    title: "AGR with the fitted piecewise-linear friction held fixed (thesis figure 7.7)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 friction: piecewise, pwl_breakpoints_lpm: [0.0, 10.0, 80.0, 400.0, 1000.0, 2000.0],
                 friction_init: fit, fric_std_rel: 0.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  missing-bhp-agr:
    title: "AGR with BHP absent below 400 l/min (thesis figure 7.8)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_min_flow_lpm: 400.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  high-flow-wellsim-agr:
    title: "AGR on the higher-flow profile (thesis 7.2.2, figures 7.9-7.10)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  high-flow-wellsim-ors:
    title: "ORS on the higher-flow profile (thesis 7.2.3, figures 7.13-7.14)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  outage-pout-ors:
    title: "ORS with p_out absent 1000-1300 s and 2000-2300 s (thesis figure 7.15)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 pout_outages_s: [[1000.0, 1300.0], [2000.0, 2300.0]]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  outage-bhp-ors:
    title: "ORS with BHP absent 1000-1300 s and 2000-2300 s (thesis figure 7.16)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: high_flow, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_outages_s: [[1000.0, 1300.0], [2000.0, 2300.0]]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  long-outage-ors:
    title: "ORS with BHP absent 1000-2800 s at several flow levels (thesis figure 7.17)"
    notebook: estimation.md
    parameters: {system: ors, plant: wellsim, flow_profile: levels, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 bhp_outages_s: [[1000.0, 2800.0]]}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  switched-filters-agr:
    title: "AGR with switched filters, one per band of q_in (thesis 7.3)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 estimator_kind: switched, switch_edges_lpm: [400.0, 1100.0], friction_init: fit}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  compressible-agr:
    title: "AGR with a compressible design model in the filter (assignment item 2)"
    notebook: estimation.md
    parameters: {system: agr, plant: wellsim, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0,
                 design_model: compressible}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-tracking-agr:
    title: "AGR set-point tracking with PI control on measured and estimated BHP (thesis 8.1)"
    notebook: control.md
    parameters: {system: agr, scenario: tracking, mud_rho_ref_kgm3: 1840.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-tracking-ors:
    title: "ORS set-point tracking with extraction and fill pump (thesis 8.2)"
    notebook: control.md
    parameters: {system: ors, scenario: tracking, step_every_measured_s: 500.0, step_every_estimated_s: 800.0}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-connection-ors:
    title: "ORS pipe connection under PI control, with and without friction feed-forward (thesis 8.2)"
    notebook: control.md
    parameters: {system: ors, scenario: connection, feedforward_compare: true}
    smoke: {t_end_s: 300.0, wellsim_cells: 40}
  control-summary:
    title: "Control summary: KPIs of every closed-loop run and the thesis's claims"
    notebook: control-summary.md
    parameters: {}
    after: [control-tracking-agr, control-tracking-ors, control-connection-ors]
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
  claims:
    title: "Claims ledger: the thesis's results against ours"
    notebook: claims.md
    parameters: {}
    smoke: {allow_missing: true}
    after: [nominal-agr, high-flow-agr, nominal-ors, delayed-agr, delayed-wellsim-agr, piecewise-friction-agr, long-outage-ors, outage-pout-ors, switched-filters-agr, control-tracking-agr, control-connection-ors, friction, identifiability]
