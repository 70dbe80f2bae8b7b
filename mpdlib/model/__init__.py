"""The design models: what the estimator believes about the well.

* :mod:`~mpdlib.model.friction` -- the friction family of thesis chapter 4;
* :mod:`~mpdlib.model.simplified` -- the simplified models of eqs 3.2-3.7 and their
  Jacobians (chapter 5);
* :mod:`~mpdlib.model.compressible` -- a compressible design model (assignment item 2).

Every model evaluates on arrays with a leading runs axis, so the single filter,
the batched filter, the design plant and the Fisher information share one copy of
each equation.
"""
