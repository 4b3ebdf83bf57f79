"""Sphinx configuration of the meshfree documentation (MyST Markdown pages, numpydoc API).

    .venv/bin/pip install -e '.[docs]'
    .venv/bin/sphinx-build -W -b html docs docs/_build/html
"""

project = "meshfree"
author = "the meshfree developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "numpydoc"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]
myst_heading_anchors = 3
autodoc_default_options = {"members": True, "undoc-members": False, "member-order": "bysource"}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_validation_checks = set()
default_role = "code"
html_theme = "alabaster"
html_title = "meshfree"
