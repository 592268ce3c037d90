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

from .rows import TIMING_COLUMNS, write_csv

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
    """The rows as a :class:`pyarrow.Table` with the column types `types`."""
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
    schema = pa.schema([(c, kinds[types[c]]) for c in columns])
    return pa.Table.from_pylist([{c: r[c] for c in columns} for r in rows], schema=schema)


def write_table(folder: Path, rows: list[dict], columns: list[str], types: dict[str, str]) -> TablePaths:
    """Write ``sweep.csv`` and ``sweep.parquet`` into `folder`, each through a temporary file."""
    import pyarrow.parquet as pq

    p_csv, p_pq = folder / TABLE_CSV, folder / TABLE_PARQUET
    write_csv(p_csv, columns, rows, tmp=folder / (TABLE_CSV + ".tmp"))
    tmp = folder / (TABLE_PARQUET + ".tmp")
    pq.write_table(arrow_table(rows, columns, types), tmp)
    os.replace(tmp, p_pq)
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
