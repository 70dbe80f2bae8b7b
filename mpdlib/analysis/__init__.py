"""Analysis of runs: what the chapters compute from the studies' results.

* metrics and comparisons of estimation runs: :mod:`~mpdlib.analysis.metrics`,
  :mod:`~mpdlib.analysis.comparisons` (variants, outages, flow levels, filters, models);
* filter consistency and filter against filter: :mod:`~mpdlib.analysis.consistency`
  (NEES, NIS, RMSE over runs), :mod:`~mpdlib.analysis.filtercompare` (UKF against EKF),
  :mod:`~mpdlib.analysis.replay` (a run's inputs through a fresh filter),
  :mod:`~mpdlib.analysis.mcchapter` (the Monte-Carlo chapter);
* identifiability: :mod:`~mpdlib.analysis.sensitivity` (channels, sensitivities),
  :mod:`~mpdlib.analysis.fisher` (Fisher information, Cramér–Rao bounds, Kalman
  covariances), :mod:`~mpdlib.analysis.bounds` (experiments and their bounds),
  :mod:`~mpdlib.analysis.identifiability` (from a study's parameters),
  :mod:`~mpdlib.analysis.identsweeps`, :mod:`~mpdlib.analysis.identcases` (the chapter);
* the high-fidelity well: :mod:`~mpdlib.analysis.verification` (its checks, shared with
  the tests), :mod:`~mpdlib.analysis.wellsummary`, :mod:`~mpdlib.analysis.frictionfit`
  and :mod:`~mpdlib.analysis.frictionsummary` (chapter 4), :mod:`~mpdlib.analysis.pressuredrop`;
* control: :mod:`~mpdlib.analysis.controlkpis`, :mod:`~mpdlib.analysis.controlsummary`;
* :mod:`~mpdlib.analysis.claims` -- the thesis's claims against our numbers.
"""
