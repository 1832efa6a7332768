"""Sphinx configuration for depthnormal."""

import depthnormal

project = "depthnormal"
author = "depthnormal developers"
copyright = "2026, depthnormal developers"
release = depthnormal.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
autodoc_default_options = {"members": True, "show-inheritance": False, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# No intersphinx: the docs build must not need the network.
html_theme = "furo"
html_title = f"depthnormal {release}"
html_static_path = ["_static"]
exclude_patterns = ["_build"]
