"""The documentation builds with Sphinx, warnings as errors (API reference from docstrings), and
the worked examples of the how-to run as doctests."""

from __future__ import annotations

import doctest
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    html = tmp_path / "html"
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-q", "-W", "-b", "html", str(ROOT / "docs"), str(html)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, f"sphinx-build failed:\n{out.stdout}\n{out.stderr}"
    assert (html / "api.html").exists()
    shutil.rmtree(html, ignore_errors=True)


def test_howto_examples_run():
    """Oracle: the outputs printed in docs/howto.md ("Write a component": a five-member component,
    a stateless resistor with only `feedthrough`, their network, its ledger and a refusal)."""
    result = doctest.testfile(
        str(ROOT / "docs" / "howto.md"), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE
    )
    assert result.failed == 0 and result.attempted >= 15


# ---------------------------------------------------------------- citations resolve
_SECTION = re.compile(r"§(\d+(?:\.\d+)?)(?:,?\s*\"([^\"]+)\")?")
_ERRATUM = re.compile(r"(?:erratum|errata(?:\.md)?`?,?\s*(?:items?)?)\s+(\d+)(?:\s*[–-]\s*(\d+))?")
_OTHER_WORK = re.compile(r"(?:19|20)\d\d, §\d")  # "(van der Schaft and Jeltsema 2014, §2.6)": a book


def _physics_sections() -> dict[str, str]:
    """Each section of docs/physics.md (headings ``## §N``/``### §N.M``, list items ``**§N.M``) and
    its text, the parent sections holding their subsections' text too."""
    text = (ROOT / "docs" / "physics.md").read_text(encoding="utf-8")
    marks = [(m.start(), m.group(1) or m.group(2)) for m in re.finditer(
        r"^#+ §(\d+(?:\.\d+)?)|\*\*§(\d+\.\d+)", text, re.M)]  # fmt: skip
    sections: dict[str, str] = {}
    for i, (start, number) in enumerate(marks):
        later = marks[i + 1 :]
        if "." in number:  # a subsection ends at the next mark
            end = later[0][0] if later else len(text)
        else:  # a section at the next section
            end = next((s for s, n in later if n.split(".")[0] != number), len(text))
        sections[number] = text[start:end]
    return sections


def _errata_items() -> set[int]:
    """The numbers of docs/errata.md: ``**Title (3, 4).**``, ``(16–19)``."""
    numbers: set[int] = set()
    text = (ROOT / "docs" / "errata.md").read_text(encoding="utf-8")
    for group in re.findall(r"\*\*[^*]*\(([\d,–\- ]+)\)\.\*\*", text):
        for part in group.split(","):
            lo, _, hi = part.strip().replace("–", "-").partition("-")
            numbers.update(range(int(lo), int(hi or lo) + 1))
    return numbers


def _cited_files():
    yield from sorted((ROOT / "src" / "phmassage").rglob("*.py"))
    yield from sorted((ROOT / "docs").glob("*.md"))
    yield from sorted((ROOT / "examples").glob("*.py"))
    yield from sorted((ROOT / "examples").glob("*.ipynb"))
    yield ROOT / "README.md"


def test_section_and_erratum_citations_resolve():
    """Oracle: every ``physics.md §N`` (and ``§N "Title"``) cited on a line that names the physics
    page (docstrings, docs pages, README, examples; physics.md's own cross-references) is a
    heading or numbered item there, and a quoted title is a bold paragraph title or heading of that
    section; every ``erratum N`` / ``errata N–M`` / ``errata, item N`` is a number of
    docs/errata.md. (The audit found "erratum 11", "§6 'Damper and friction'", "option 2".)"""
    sections = _physics_sections()
    assert {"1", "3.2", "6", "9.3", "11", "12"} <= set(sections)  # the parser sees the page
    items = _errata_items()
    assert {1, 10, 16, 19, 23, 27} <= items and 11 not in items
    bad = []
    for path in _cited_files():
        own = path.name == "physics.md"
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            where = f"{path.relative_to(ROOT)}:{lineno}"
            if own or "physics.md" in line or "{doc}`physics`" in line:
                for m in _SECTION.finditer(line):
                    if own and _OTHER_WORK.search(line[max(0, m.start() - 6) : m.end()]):
                        continue
                    number, title = m.groups()
                    if number not in sections:
                        bad.append(f"{where}: §{number} is not a section of physics.md")
                    elif title and not re.search(
                        rf"(\*\*|^#+ §\S+ ){re.escape(title)}", sections[number], re.M | re.I
                    ):
                        bad.append(f'{where}: §{number} has no paragraph "{title}"')
            for m in _ERRATUM.finditer(line):
                lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
                missing = [n for n in range(lo, hi + 1) if n not in items]
                if missing:
                    bad.append(f"{where}: errata item(s) {missing} not in docs/errata.md")
    assert not bad, "\n".join(bad)
