"""Execute the example notebooks and store their outputs (the notebooks' single source of outputs).

    PYTHONPATH=$PWD/src python tests/examples/refresh_notebooks.py            # every notebook
    PYTHONPATH=$PWD/src python tests/examples/refresh_notebooks.py tissue     # one of them

For each ``examples/<name>.ipynb`` this

1. executes it top to bottom at the full setting (``PHMASSAGE_QUICK=0``) and keeps those outputs
   (figures as inline PNG);
2. executes it again at the quick setting (``PHMASSAGE_QUICK=1``) and reads the line printed by
   its cell tagged ``key-figures`` (``key figures: {json}``);
3. writes the full-setting notebook with, in its metadata ``phmassage``, the quick-setting key
   figures and the SHA-256 of its code cells; its PNG figures are stored with a 64-colour
   palette (a quarter of the size of matplotlib's RGBA, no visible loss for line plots).

``tests/examples/test_notebooks.py`` recomputes the quick-setting key figures and compares them
with the stored ones, and checks the digest, so a notebook whose code or whose library results
changed since its outputs were stored fails the suite until this script is run again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
QUICK_ENV = "PHMASSAGE_QUICK"
KEY_TAG = "key-figures"
KEY_PREFIX = "key figures:"
METADATA = "phmassage"
#: relative tolerance of the key-figure comparison (the same operations in the same order give
#: identical numbers; 1e-6 leaves room for another BLAS, not for a changed result)
KEY_RTOL = 1e-6
#: absolute floor of the comparison, for figures that are exactly zero (SI values of order 1e-3…1e2)
KEY_ATOL = 1e-12


@contextlib.contextmanager
def _environment(**values):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def execute(nb, *, quick: bool, timeout: int = 900):
    """Execute notebook `nb` (an nbformat node, modified in place) with the kernel cwd in examples/."""
    from nbclient import NotebookClient

    os.environ.pop("MPLBACKEND", None)  # the notebooks draw with the inline backend
    with _environment(**{QUICK_ENV: "1" if quick else "0"}):
        client = NotebookClient(
            nb,
            timeout=timeout,
            kernel_name="python3",
            record_timing=False,
            resources={"metadata": {"path": str(EXAMPLES)}},
        )
        client.execute()
    return nb


def code_digest(nb) -> str:
    """SHA-256 of the notebook's code cells (sources in order): what the stored outputs came from."""
    h = hashlib.sha256()
    for cell in nb.cells:
        if cell.cell_type == "code":
            h.update(cell.source.encode())
            h.update(b"\0")
    return h.hexdigest()


def key_figures(nb) -> dict:
    """The dict printed by the cell tagged ``key-figures`` (``key figures: {json}``)."""
    tagged = [c for c in nb.cells if KEY_TAG in c.get("metadata", {}).get("tags", ())]
    if len(tagged) != 1:
        raise ValueError(f"expected one cell tagged {KEY_TAG!r}; found {len(tagged)}")
    outputs = tagged[0].get("outputs", ())
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    for line in text.splitlines():
        if line.startswith(KEY_PREFIX):
            return json.loads(line[len(KEY_PREFIX) :])
    raise ValueError(f"the {KEY_TAG!r} cell printed no line starting with {KEY_PREFIX!r}")


def key_differences(stored: dict, fresh: dict) -> list[str]:
    """The key figures that differ (missing, extra, or beyond KEY_RTOL), as readable lines."""
    out = [f"{k}: stored but not computed" for k in sorted(set(stored) - set(fresh))]
    out += [f"{k}: computed but not stored" for k in sorted(set(fresh) - set(stored))]
    for k in sorted(set(stored) & set(fresh)):
        a, b = stored[k], fresh[k]
        if not math.isclose(a, b, rel_tol=KEY_RTOL, abs_tol=KEY_ATOL):
            change = abs(a - b) / max(abs(a), 1e-300)
            out.append(f"{k}: stored {a!r}, now {b!r} (relative change {change:.1e})")
    return out


def errors(nb) -> list[str]:
    """Error outputs of the executed notebook, as text."""
    return [
        f"{o.get('ename')}: {o.get('evalue')}"
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", ())
        if o.get("output_type") == "error"
    ]


def sections_without_figures(nb) -> list[str]:
    """Level-2 headings (``## …``) under which no code cell stored a PNG figure."""
    sections: dict[str, bool] = {}
    current = None
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("## "):
                    current = line[3:].strip()
                    sections[current] = False
        elif current is not None and any("image/png" in o.get("data", {}) for o in cell.get("outputs", ())):
            sections[current] = True
    return [name for name, has_figure in sections.items() if not has_figure]


def compact_png(data: str) -> str:
    """A base64 PNG re-encoded with a 64-colour palette on white (Pillow, no dithering)."""
    import base64
    import io

    from PIL import Image

    image = Image.open(io.BytesIO(base64.b64decode(data))).convert("RGBA")
    flat = Image.new("RGB", image.size, "white")
    flat.paste(image, mask=image.getchannel("A"))
    out = io.BytesIO()
    flat.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        out, "PNG", optimize=True
    )
    return base64.b64encode(out.getvalue()).decode("ascii")


def refresh(path: Path) -> dict:
    """Execute `path` at the full and the quick setting; store the full outputs and the quick key."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    full = execute(nbformat.from_dict(nb), quick=False)
    wall_full = time.perf_counter() - t0
    problems = errors(full)
    if problems:
        raise RuntimeError(f"{path.name} failed at the full setting: {problems}")
    quick = execute(nbformat.from_dict(nb), quick=True)
    problems = errors(quick)
    if problems:
        raise RuntimeError(f"{path.name} failed at the quick setting: {problems}")
    for cell in full.cells:
        for o in cell.get("outputs", ()):
            if "image/png" in o.get("data", {}):
                o["data"]["image/png"] = compact_png(o["data"]["image/png"])
    full.metadata[METADATA] = {
        "quick_key_figures": key_figures(quick),
        "code_sha256": code_digest(full),
        "full_setting_wall_time_s": round(wall_full, 1),
    }
    nbformat.write(full, path)
    return {"name": path.stem, "wall_full_s": wall_full, "bytes": path.stat().st_size}


def main(argv: list[str]) -> int:
    names = argv or sorted(p.stem for p in EXAMPLES.glob("*.ipynb"))
    for name in names:
        info = refresh(EXAMPLES / f"{name}.ipynb")
        print(f"{info['name']}: full setting {info['wall_full_s']:.1f} s, {info['bytes'] / 1024:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
