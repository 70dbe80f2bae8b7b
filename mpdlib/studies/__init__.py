"""The study runner: one simulation loop, its presets, their parameters and results.

* :mod:`~mpdlib.studies.profiles` -- the reconstructed pump schedules;
* :mod:`~mpdlib.studies.estimation` -- estimation studies (chapters 6, 7);
* :mod:`~mpdlib.studies.control` -- closed-loop studies (chapter 8);
* :mod:`~mpdlib.studies.sweep` -- parameter sweeps on dask into one resumable table.
"""
