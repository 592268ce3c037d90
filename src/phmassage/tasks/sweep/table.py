"""The final table of a sweep: ``sweep.csv`` and ``sweep.parquet`` (pyarrow), ordered by point.

Runs are deterministic, so the tables of two back ends are identical except for the timing
columns :data:`~phmassage.tasks.sweep.rows.TIMING_COLUMNS`, which :func:`comparable` drops.
pyarrow is imported on first use.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

from ...errors import ResourceError
from .rows import TIMING_COLUMNS, to_text, write_csv

__all__ = [
    "TABLE_CSV",
    "TABLE_PARQUET",
    "TablePaths",
    "arrow_table",
    "write_table",
    "read_table",
    "comparable",
]

#: file names of the table in the output folder
TABLE_CSV = "sweep.csv"
TABLE_PARQUET = "sweep.parquet"


class TablePaths(NamedTuple):
    """Where :func:`write_table` wrote the table."""

    csv: Path
    parquet: Path


def arrow_table(rows: list[dict], columns: list[str], types: dict[str, str]):
    """The rows as a :class:`pyarrow.Table` with the column types `types`.

    Every cell goes in with its column's type whatever the failures: None is null; a cell of a
    ``string`` column that is not text is stored as its CSV text (:func:`~.rows.to_text`), so
    mixed parameter values never make the write fail.
    """
    import pyarrow as pa

    kinds = {
        "float": pa.float64(),
        "int": pa.int64(),
        "bool": pa.bool_(),
        "string": pa.string(),
        "float_list": pa.list_(pa.float64()),
    }
    schema = pa.schema([(c, kinds[types[c]]) for c in columns])
    strings = [c for c in columns if types[c] == "string"]

    def cell(r, c):
        v = r[c]
        return to_text(v) if c in strings and v is not None and not isinstance(v, str) else v

    return pa.Table.from_pylist([{c: cell(r, c) for c in columns} for r in rows], schema=schema)


def write_table(folder: Path, rows: list[dict], columns: list[str], types: dict[str, str]) -> TablePaths:
    """Write ``sweep.csv``, then ``sweep.parquet``, into `folder`, each through a temporary file.

    Raises
    ------
    ResourceError
        If either cannot be written; when it is the Parquet file, ``sweep.csv`` is written
        (the message says so).
    """
    p_csv, p_pq = folder / TABLE_CSV, folder / TABLE_PARQUET
    try:
        write_csv(p_csv, columns, rows, tmp=folder / (TABLE_CSV + ".tmp"))
    except OSError as exc:
        raise ResourceError(f"cannot write the sweep table `{p_csv}`: {exc}") from exc
    tmp = folder / (TABLE_PARQUET + ".tmp")
    try:
        import pyarrow.parquet as pq

        pq.write_table(arrow_table(rows, columns, types), tmp)
        os.replace(tmp, p_pq)
    except Exception as exc:  # pyarrow's errors are many; the CSV table stands either way
        tmp.unlink(missing_ok=True)
        raise ResourceError(
            f"cannot write `{p_pq}` ({type(exc).__name__}: {exc}); the same table is in `{p_csv}`"
        ) from exc
    return TablePaths(p_csv, p_pq)


def read_table(path) -> list[dict]:
    """Rows of a ``sweep.parquet`` (or of a sweep folder) as a list of dicts, in point order."""
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / TABLE_PARQUET
    return pq.read_table(path).to_pylist()


def comparable(rows: Iterable[dict]) -> list[dict]:
    """Rows without the :data:`TIMING_COLUMNS`: what must agree between back ends."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]
