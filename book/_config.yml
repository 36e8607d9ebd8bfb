# Jupyter Book 1 configuration.  The book is built from a staged copy of this folder
# (build/site/<profile>/) that also holds the notebooks papermill executed and the generated
# reproduction report; see lfdbook/book/harness.py.  Nothing here reaches the network at build time.
title: "Learning navigation and manipulation primitives from demonstration"
author: the lfdbook authors
copyright: "2026"
logo: ""
only_build_toc_files: true

execute:
  # papermill already executed every notebook with the chosen PROFILE.
  execute_notebooks: "off"

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_download_button: true
  home_page_in_navbar: true
  extra_footer: "Executed headless by papermill; numbers on each page come from that run."

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""
  thebe: false

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence
    - deflist

sphinx:
  # The API reference (api/, written by lfdbook/book/api.py when the book is staged) is filled
  # from the numpydoc docstrings; napoleon reads numpydoc sections and ships with Sphinx.
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.autosummary
    - sphinx.ext.napoleon
  config:
    autosummary_generate: false
    autodoc_member_order: bysource
    autodoc_typehints: description
    napoleon_google_docstring: false
    napoleon_numpy_docstring: true
    # Static files live in _assets/, published under _static/.  The book deliberately has no
    # _static/ folder: Jupyter Book would add every .js file found there (all of MathJax) to
    # every page.  The harness copies a local MathJax into _assets/mathjax/ of the stage, so
    # math renders offline instead of from a CDN.
    html_static_path: ["_assets"]
    html_css_files: ["lfdbook.css"]
    mathjax_path: mathjax/tex-chtml.js
    html_show_copyright: true
    # GitHub-style anchors for headings, so that a link such as
    # [Welch's t-test](00s_statistics.ipynb#welchs-t-test) finds its section on another page.
    myst_heading_anchors: 3
    suppress_warnings: ["myst.header"]
    nb_merge_streams: true
