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
