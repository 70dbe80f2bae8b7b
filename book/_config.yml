# Jupyter Book 1 (Sphinx engine) configuration. Built by `make book`.
# The notebooks are executed by tools/run_chapter.py (papermill) before the build,
# never by jupyter-book itself. The HTML must load nothing from the internet.
title: "Dual-gradient MPD: estimation and control, reproduced"
author: "The mpdlib authors"
copyright: "2025–2026"
logo: ""

# Only the pages listed in _toc.yml (generated from notebooks/studies.yml) are
# built; the rest is excluded so results tables, metrics, READMEs and temporary
# files never become pages or warnings.
only_build_toc_files: true
exclude_patterns:
  - _build
  - "**.ipynb_checkpoints"
  - ".*"
  - "**/.*"
  - "README*"
  - "*.csv"
  - "*.json"
  - "*.tmp.ipynb"
  - Thumbs.db
  - .DS_Store

execute:
  execute_notebooks: "off"

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - dollarmath
    - deflist
    - substitution
  myst_url_schemes: [mailto, http, https]
  myst_dmath_double_inline: true

html:
  favicon: ""
  use_edit_page_button: false
  use_repository_button: false
  use_issues_button: false
  use_multitoc_numbering: true
  extra_footer: ""
  home_page_in_navbar: true
  baseurl: ""
  analytics:
    google_analytics_id: ""
    plausible_analytics_domain: ""
    plausible_analytics_url: ""
  comments:
    hypothesis: false
    utterances: false
  announcement: ""

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  colab_url: ""
  deepnote_url: ""
  thebe: false

repository:
  url: ""
  path_to_book: book
  branch: main

latex:
  latex_engine: pdflatex

sphinx:
  # Sphinx 7.4 writes sphinx-thebe's inline script twice ("THEBE_JS_URL has already been
  # declared" in the console); back-port of sphinx-doc/sphinx#13402
  local_extensions:
    sphinx_js_dedupe: _ext
    # the index page's results table, from every chapter's summary box (metrics.summary)
    results_table: _ext
  extra_extensions:
    - sphinx.ext.mathjax
    - sphinx-mathjax-offline
  config:
    numfig: true
    numfig_secnum_depth: 1
    # MathJax comes from _static/mathjax (sphinx-mathjax-offline sets mathjax_path).
    # myst-nb would load require.js and the widget manager from CDNs on pages
    # with ipywidgets state; there are none, and nothing may load remotely.
    nb_ipywidgets_js: {}
    # text/markdown outputs of code cells are parsed as MyST (tables, math, roles)
    nb_render_markdown_format: myst
    # an empty default mode makes pydata-sphinx-theme log "Got invalid theme mode" on first visit
    html_context:
      default_mode: auto
    html_show_sourcelink: false
