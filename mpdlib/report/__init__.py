"""Book helpers: the tables, figures and page text of the chapters.

* :mod:`~mpdlib.report.tables` -- Markdown and HTML tables, the parameter box;
* :mod:`~mpdlib.report.plotting` -- the estimation chapters' figures;
* :mod:`~mpdlib.report.estimationpage` -- the estimation chapters' text;
* :mod:`~mpdlib.report.wellplots`, :mod:`~mpdlib.report.identpage`,
  :mod:`~mpdlib.report.mcpage`, :mod:`~mpdlib.report.ukfpage`,
  :mod:`~mpdlib.report.controlplots` -- the other chapters' figures and text;
* :mod:`~mpdlib.report.metricsjson` -- the chapters' metrics files.
"""
