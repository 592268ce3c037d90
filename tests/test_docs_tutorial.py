"""The tutorial "Modeling with ports and Dirac structures" runs, and so does the worked example of
the sign convention.

Oracle: the pages' own assertions (closed forms of each bond-graph classic, the ledger's check)
and the doctest output of docs/conventions.md (the lever and the gear compose to +3).
"""

from __future__ import annotations

import doctest
from pathlib import Path

from tests.test_docs_examples import blocks

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_tutorial_ports_runs(capsys):
    code = blocks("tutorial-ports.md")
    assert len(code) >= 7
    namespace = {"__name__": "docs_tutorial_ports"}
    for k, block in enumerate(code):
        exec(compile(block, f"tutorial-ports.md[block {k}]", "exec"), namespace)
    out = capsys.readouterr().out
    assert "1. inputs of `spring.p`, `damper.p` from `mass.p`" in out
    assert "Remedy: merge them" in out


def test_conventions_worked_example():
    result = doctest.testfile(
        str(DOCS / "conventions.md"), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE
    )
    assert result.failed == 0 and result.attempted >= 3
