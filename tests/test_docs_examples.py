"""The code on the how-to pages runs: each page's Python blocks in order, then its test functions.

Oracle: the pages' own assertions (and their `test_*` functions, as pytest would collect them
from a module made of those blocks).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
PAGES = ("howto-testing.md", "howto-symbolic.md")
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def blocks(page: str) -> list[str]:
    return _BLOCK.findall((DOCS / page).read_text(encoding="utf-8"))


@pytest.mark.parametrize("page", PAGES)
def test_page_code_runs(page, capsys):
    code = blocks(page)
    assert code, f"{page} has no python blocks"
    namespace = {"__name__": f"docs_{page.replace('-', '_').removesuffix('.md')}"}
    for k, block in enumerate(code):
        exec(compile(block, f"{page}[block {k}]", "exec"), namespace)
    tests = [v for name, v in namespace.items() if name.startswith("test_") and callable(v)]
    for test in tests:
        test()
    assert page != "howto-testing.md" or len(tests) >= 5
