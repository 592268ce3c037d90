"""Sphinx configuration: Markdown pages (MyST), the notebook gallery (MyST-NB) and an API reference."""

from importlib.metadata import version as _version

project = "phmassage"
author = "phmassage developers"
release = _version("phmassage")
extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
# the gallery (docs/gallery/*.ipynb, links to examples/) renders the outputs stored in the
# notebooks; tests/examples/test_notebooks.py keeps them current
nb_execution_mode = "off"
nb_render_markdown_format = "myst"  # the notebooks print their tables as Markdown outputs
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


def _gallery_links(app, docname, source):
    """Notebooks link to docs pages as ``../docs/page.md`` (right from examples/); in the gallery
    (docs/gallery/) the same page is ``../page.md``."""
    if docname.startswith("gallery/"):
        source[0] = source[0].replace("](../docs/", "](../")


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("source-read", _gallery_links)
