#  chapter id -> notebook + parameter overrides. The page is book/<id>.ipynb -> <id>.html
chapters:
  nominal-agr:
    title: "Nominal AGR: EKF against the design model (thesis 6.1)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal}
  nominal-ors:
    title: "Nominal ORS with the fill pump (thesis 6.3)"
    notebook: estimation.md
    parameters: {system: ors, flow_profile: nominal}
  high-flow-agr:
    title: "AGR at unphysically high flow (thesis 6.2)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, flow_scale: 20.0, q_max_lpm: 40000.0}
  delayed-agr:
    title: "AGR with BHP every 30 s, 30 s late (thesis 6.4)"
    notebook: estimation.md
    parameters: {system: agr, flow_profile: nominal, bhp_interval_s: 30.0, bhp_delay_s: 30.0}
