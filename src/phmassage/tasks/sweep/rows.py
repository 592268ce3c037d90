"""One row of a sweep table: its columns and their types, plain values and the text form of a cell.

A row is a dict: ``point``, the swept dotted parameters, then :data:`METRIC_COLUMNS`. The CSV
files (the journal and ``sweep.csv``) hold cells as text (:func:`to_text`, :func:`from_text`);
Parquet holds them typed by :func:`column_types`.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .spec import SweepSpec

__all__ = [
    "METRIC_COLUMNS",
    "TIMING_COLUMNS",
    "plain_value",
    "column_types",
    "to_text",
    "from_text",
    "normalise_row",
    "write_csv",
]

#: result columns of every row, after ``point`` and the swept parameters, with their types
METRIC_COLUMNS: dict[str, str] = {
    "task": "string",
    "scenario": "string",
    "controller": "string",
    "duration_s": "float",
    "peak_normal_force_N": "float",
    "mean_normal_force_N": "float",
    "contact_fraction": "float",
    "energy_dissipated_J": "float",
    "ledger_residual_max_J": "float",
    "ledger_residual_rel": "float",
    "coupled_stable": "bool",
    "books_close": "bool",
    "max_penetration_m": "float",
    "force_ripple_N": "float",
    "loss_of_contact_count": "int",
    "min_tank_energy_J": "float",
    "solver_status": "int",
    "solver_message": "string",
    "error": "string",
    "warnings": "string",
    "wall_time_s": "float",
}

#: columns that depend on the machine and its load; dropped by :func:`comparable`
TIMING_COLUMNS = ("wall_time_s",)


def plain_value(v):
    """`v` as a plain Python value (numpy arrays as lists, numpy scalars as Python scalars)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _is_number(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def _type_of_values(values) -> str:
    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool | np.bool_) for v in vals):
        return "bool"
    if all(_is_number(v) for v in vals):
        return "float"
    if all(isinstance(v, list | tuple) and all(_is_number(e) for e in v) for v in vals):
        return "float_list"
    return "string"


def column_types(spec: SweepSpec) -> dict[str, str]:
    """Column → ``"int"``, ``"float"``, ``"bool"``, ``"float_list"`` or ``"string"``.

    A swept column's type comes from its values (the spec's, typed by their parameter).
    """
    types = {"point": "int"}
    for j, name in enumerate(spec.parameters):
        types[name] = _type_of_values([p[j] for p in spec.points])
    types.update(METRIC_COLUMNS)
    return types


def to_text(v) -> str:
    """The CSV cell of a value: "" for None, ``true``/``false``, floats by repr, lists as JSON."""
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, list | tuple):
        return json.dumps(v)
    return str(v)


def from_text(text: str, kind: str):
    """The value of a CSV cell of column type `kind` ("" is None except for strings)."""
    if kind == "string":
        return text
    if text == "":
        return None
    if kind == "float":
        return float(text)
    if kind == "int":
        return int(text)
    if kind == "bool":
        return {"true": True, "false": False}[text]
    if kind == "float_list":
        return [float(v) for v in json.loads(text)]
    raise AssertionError(kind)  # pragma: no cover


def normalise_row(row: dict, spec: SweepSpec, types: dict[str, str]) -> dict:
    """A row in column order with the spec's own parameter values (exact) and typed metrics."""
    out = {"point": int(row["point"])}
    for name, value in zip(spec.parameters, spec.points[out["point"]]):
        out[name] = value
    for name in METRIC_COLUMNS:
        v = row.get(name)
        kind = types[name]
        if v is not None and kind == "float":
            v = float(v)
        elif v is not None and kind == "int":
            v = int(v)
        elif v is not None and kind == "bool":
            v = bool(v)
        elif kind == "string":
            v = "" if v is None else str(v)
        out[name] = v
    return out


def write_csv(path: Path, columns: list[str], rows: Iterable[dict], *, tmp: Path) -> None:
    """Write the header and `rows` (cells by :func:`to_text`) to `tmp`, then move it onto `path`.

    `path` is never left half-written: an interruption leaves the old file or the new one.
    """
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([to_text(r[c]) for c in columns])
    os.replace(tmp, path)
