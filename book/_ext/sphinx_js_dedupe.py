"""Back-port of sphinx-doc/sphinx#13402 for Sphinx 7.4 (jupyter-book 1 pins sphinx~=7.0)."""
from sphinx.builders.html import StandaloneHTMLBuilder

_orig = StandaloneHTMLBuilder.add_js_file


def _add_js_file(self, filename, **kwargs):
    return _orig(self, filename or "", **kwargs)


def setup(app):
    StandaloneHTMLBuilder.add_js_file = _add_js_file
    return {"parallel_read_safe": True, "parallel_write_safe": True}
