"""Analysis of runs: metrics, identifiability, friction fits and the claims ledger.

* :mod:`~mpdlib.analysis.metrics` -- headline metrics of a run;
* :mod:`~mpdlib.analysis.identifiability` -- Fisher information and Cramér–Rao bounds;
* :mod:`~mpdlib.analysis.frictionfit` -- the chapter-4 fits to the high-fidelity well;
* :mod:`~mpdlib.analysis.claims` -- the thesis's claims against our numbers.
"""
