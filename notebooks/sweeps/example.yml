# The example parameter sweep of `make sweep` (tools/sweep_example.py): estimation on the
# design plant, the friction factor's initial std times the BHP telemetry, 3 seeds each,
# 1200 s runs: 3 x 2 x 3 = 18 runs.
#
# Copy it to write another sweep, and run it with `make sweep GRID=<your file>`; or change
# an axis or a fixed value from the command line:
#   make sweep SWEEP="fric_std_rel=[0.01,0.1] t_end_s=600"
# Names and values are checked against the study's schema (mpdlib.studies.estimation.StudyConfig
# for estimation) before anything runs.

# the study every run is: estimation or control (mpdlib.studies.sweep.STUDIES)
study: estimation

# optional: start from a chapter's studies entry (notebooks/studies.yml), keeping the
# parameters the study takes (`fixed:` then goes on top), e.g.
# chapter: delayed-agr

# the parameters of every run
fixed:
  plant: design
  t_end_s: 1200.0

# parameter name -> list of values; the sweep is every combination of the axes.  Names
# joined by commas move together (a zipped axis): one list of values per grid point.
grid:
  fric_std_rel: [1.0e-3, 0.05, 0.5]
  bhp_interval_s, bhp_delay_s: [[1.0, 0.0], [30.0, 30.0]]

# seeds of every grid point: N for 0..N-1, or a list of seeds
seeds: 3

# the JSON-lines table (relative to the repository); a second run runs only what is missing
out: build/sweeps/example.jsonl

# the metrics of the summary printed at the end (mean +- std over the seeds, per grid point)
metrics: [bhp_rmse_bar, bhp_rmse_steady_bar, fqref_err_final_rel, fqref_std_final_bar, n_rollbacks]
