"""Sphinx configuration for depthnormal."""

import pathlib
import shutil

from sphinx.errors import ConfigError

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
# Every op states its frames and orientations in a "Conventions:" section.
napoleon_custom_sections = ["Conventions"]
# No intersphinx: the docs build must not need the network.
html_theme = "furo"
html_title = f"depthnormal {release}"
html_static_path = ["_static"]
exclude_patterns = ["_build", "node_modules"]

# Math renders offline: MathJax comes from npm (`npm ci --prefix docs`, pinned in
# docs/package-lock.json) and is copied into the build, never loaded from a CDN.
# The single-file SVG build needs no font files.
_MATHJAX = pathlib.Path(__file__).parent / "node_modules" / "mathjax" / "es5" / "tex-svg-full.js"
mathjax_path = "mathjax/tex-svg-full.js"


def _copy_mathjax(app, exception):
    if exception is None and app.builder.format == "html":
        target = pathlib.Path(app.outdir) / "_static" / "mathjax"
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(_MATHJAX, target / _MATHJAX.name)


def setup(app):
    if not _MATHJAX.exists():
        raise ConfigError(f"MathJax is missing ({_MATHJAX}): run `npm ci --prefix docs` first")
    app.connect("build-finished", _copy_mathjax)
