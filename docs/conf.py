"""Sphinx configuration: Markdown pages (MyST) and an API reference from the docstrings."""

from importlib.metadata import version as _version

project = "phmassage"
author = "phmassage developers"
release = _version("phmassage")
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
myst_heading_anchors = 3
html_theme = "alabaster"
suppress_warnings = ["myst.xref_missing"]
napoleon_use_ivar = True
suppress_warnings.append("ref.python")  # attribute names such as `name` exist on several classes


def _escape_bars(app, what, name, obj, options, lines):
    """Docstrings use |x| for norms and absolute values; reST would read them as substitutions."""
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        if "|" in line and not stripped.startswith(("|", "+")):
            lines[i] = line.replace("\\|", "|").replace("|", "\\|")


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
