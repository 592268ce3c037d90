"""The example notebooks are stored with current outputs (marker `notebooks` for the executions).

Oracle: the notebook file itself. ``tests/examples/refresh_notebooks.py`` executes each notebook at
the full setting, stores those outputs, executes it again at the quick setting
(``PHMASSAGE_QUICK=1``) and stores in the notebook's metadata the key figures its cell tagged
``key-figures`` printed then, with the SHA-256 of its code cells. Against that record:

* ``test_notebook_is_stored_executed`` (no execution) fails when a notebook was saved without
  outputs, executed out of order or partly (execution counts not 1, 2, 3, … over the code cells),
  has a level-2 section without a stored PNG figure, lacks the recorded key figures, grew past
  the size budget, or had its code edited since its outputs were stored (digest mismatch);
* ``test_notebook_key_figures_are_current`` re-executes the notebook in quick mode and fails on
  any error, or when a key figure differs from the recorded one by more than 1e-6 relative
  (``KEY_RTOL``): a change in the library that changes a result the notebook shows (a force, an
  energy, a restitution, a verdict) changes its quick-setting figures too, since the quick
  setting runs the same code on shorter runs and smaller grids. Then the stored outputs are
  stale, and running the refresh script brings outputs and record up to date together.

A change that only shows after the quick setting's shorter durations would escape the second
test; every key figure is chosen so that the quick runs reach it (peak forces after the ramp-in,
closed-form impacts, the refusal of a gain, a tank emptying in the first press).
"""

from __future__ import annotations

import pytest
from tests.examples.refresh_notebooks import (
    EXAMPLES,
    KEY_RTOL,
    METADATA,
    code_digest,
    errors,
    execute,
    key_differences,
    key_figures,
    sections_without_figures,
)

NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
DOCS = EXAMPLES.parent / "docs"
MAX_BYTES = 400_000  # a few hundred kB per notebook: PNGs at ~80 dpi with a 64-colour palette
REFRESH = "run `PYTHONPATH=$PWD/src python tests/examples/refresh_notebooks.py {name}`"


def test_there_are_notebooks():
    """The gallery of issue 19: the paper's figures, passivity, tissue and the three techniques."""
    expected = {"paper_figures", "passivity", "tissue", "pressing", "kneading", "plucking"}
    assert {p.stem for p in NOTEBOOKS} >= expected


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_in_the_gallery(path):
    """docs/gallery/<name>.ipynb is a link to the notebook and docs/gallery.md lists its page."""
    link = DOCS / "gallery" / path.name
    assert link.is_symlink() and link.resolve() == path.resolve(), (
        f"docs/gallery/{path.name} must link to ../../examples/{path.name}"
    )
    assert f"gallery/{path.stem}\n" in (DOCS / "gallery.md").read_text(), f"docs/gallery.md lacks {path.stem}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_executed(path):
    """Stored outputs: executed top to bottom, a figure per section, the quick record, current code."""
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    hint = REFRESH.format(name=path.stem)
    counts = [c.get("execution_count") for c in nb.cells if c.cell_type == "code"]
    assert counts == list(range(1, len(counts) + 1)), f"{path.name}: not executed top to bottom; {hint}"
    assert not errors(nb), f"{path.name}: stored outputs contain errors {errors(nb)}"
    missing = sections_without_figures(nb)
    assert not missing, f"{path.name}: sections without a stored figure: {missing}; {hint}"
    record = nb.metadata.get(METADATA, {})
    assert record.get("quick_key_figures"), f"{path.name}: no recorded quick-setting key figures; {hint}"
    assert key_figures(nb), f"{path.name}: the key-figures cell printed nothing"
    assert record.get("code_sha256") == code_digest(nb), (
        f"{path.name}: code changed since its outputs were stored; {hint}"
    )
    size = path.stat().st_size
    assert size <= MAX_BYTES, f"{path.name}: {size / 1024:.0f} kB, over the {MAX_BYTES / 1024:.0f} kB budget"


@pytest.mark.notebooks
@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_key_figures_are_current(path):
    """Quick re-execution reproduces the recorded quick-setting key figures to KEY_RTOL."""
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("nbclient")
    stored = nbformat.read(path, as_version=4)
    nb = execute(nbformat.read(path, as_version=4), quick=True, timeout=600)
    assert not errors(nb), f"{path.name} failed in quick mode: {errors(nb)}"
    differences = key_differences(stored.metadata[METADATA]["quick_key_figures"], key_figures(nb))
    assert not differences, (
        f"{path.name}: stored outputs are stale (key figures moved by more than {KEY_RTOL:g} relative):\n  "
        + "\n  ".join(differences)
        + f"\n{REFRESH.format(name=path.stem)}"
    )
