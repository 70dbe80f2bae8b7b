"""Book helpers: tables and figures for the chapters' pages.

* :mod:`~mpdlib.report.tables` -- Markdown and HTML tables;
* :mod:`~mpdlib.report.plotting` -- the book's figures.
"""
