"""The study runner: one simulation loop, its presets, their parameters and results.

* :mod:`~mpdlib.studies.loop` -- :func:`~mpdlib.studies.loop.simulate`: plant -> sensors ->
  estimator -> controller -> pumps, one ``dt`` for every part;
* :mod:`~mpdlib.studies.schema` -- parameter schemas: names, defaults, units, ranges, once;
* :mod:`~mpdlib.studies.build` -- the components of a study from its parameters;
* :mod:`~mpdlib.studies.columns` -- the results table of an estimation run;
* :mod:`~mpdlib.studies.estimation` -- estimation studies (chapters 6, 7): ``run_study``;
* :mod:`~mpdlib.studies.montecarlo` -- many seeds at once on the design plant: ``run_batch``;
* :mod:`~mpdlib.studies.control` -- closed-loop studies (chapter 8): ``run_control``;
* :mod:`~mpdlib.studies.controlchapter` -- the control chapters' plan of runs;
* :mod:`~mpdlib.studies.profiles` -- the reconstructed pump schedules;
* :mod:`~mpdlib.studies.sweep` -- parameter sweeps on dask into one resumable table.
"""
