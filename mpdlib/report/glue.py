"""Numbers, strings and tables glued into a page's prose (myst-nb ``{glue:text}`` and ``{glue:md}``).

Nothing is displayed where it is glued; the page's text places it.
"""

import numpy as np


def _glue(name, value):
    from myst_nb import glue as myst_glue
    myst_glue(name, value.item() if isinstance(value, np.generic) else value, display=False)


def glue(**values):
    """Glue each value under its name (numpy scalars as Python numbers)."""
    for name, v in values.items():
        _glue(name, v)


def glue_tree(prefix, values):
    """Glue the numbers, strings and Markdown of ``values`` as ``prefix.key``; nested dicts give ``prefix.key.sub``.

    A nested ``metrics`` dict and values of other types (arrays, lists) are skipped.
    """
    from IPython.display import Markdown
    for k, v in values.items():
        if isinstance(v, dict) and k != "metrics":
            glue_tree(f"{prefix}.{k}", v)
        elif isinstance(v, (int, float, str, np.generic, Markdown)):
            _glue(f"{prefix}.{k}", v)


def glue_table(name, headers, rows, nd=3):
    """Glue a Markdown table (:func:`mpdlib.report.tables.markdown_table`) for a ``{glue:md}`` directive."""
    from IPython.display import Markdown
    from mpdlib.report.tables import markdown_table
    _glue(name, Markdown(markdown_table(headers, rows, nd=nd)))
