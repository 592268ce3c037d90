"""The journal of a sweep: finished rows appended to a CSV as they come, so an interrupted sweep resumes.

Every finished row is appended to ``sweep.journal.csv`` in the output folder and flushed (and
fsynced) at once. Run again with the same specification, a sweep takes the journal's rows
(:func:`finished_rows`) and runs only the other points; the journal is first rewritten with its
valid rows only (:class:`Journal`), so a line torn by the interruption does not stay behind.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable
from pathlib import Path

from ...errors import FileFormatError, ParameterError
from .rows import METRIC_COLUMNS, from_text, normalise_row, to_text, write_csv
from .spec import SPEC_JSON, SweepSpec

__all__ = ["JOURNAL", "finished_rows", "read_journal", "Journal"]

#: file name of the journal in the output folder
JOURNAL = "sweep.journal.csv"


def finished_rows(folder: Path, spec: SweepSpec, types: dict[str, str]) -> dict[int, dict]:
    """The rows a previous run of `spec` journaled in `folder`, by point; writes ``sweep.json``.

    Raises
    ------
    ParameterError
        If `folder` holds the journal of a different sweep (its ``sweep.json`` differs or is
        missing), or a journal whose columns are not those of `spec`.
    """
    spec_path = folder / SPEC_JSON
    spec_json = spec.to_json()
    journal_path = folder / JOURNAL
    done: dict[int, dict] = {}
    if journal_path.exists():
        old = _read_spec(spec_path) if spec_path.exists() else None
        if old != json.loads(json.dumps(spec_json)):
            raise ParameterError(
                f"`out` = {str(folder)!r} holds the journal of a different sweep; "
                "use another folder or delete it to start over."
            )
        done = read_journal(journal_path, spec, types)
    spec_path.write_text(json.dumps(spec_json, indent=2) + "\n")
    return done


def _read_spec(path: Path):
    """The JSON of a ``sweep.json``; FileFormatError if it is not a sweep specification."""
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise FileFormatError(
            f"`{path}` is not a sweep specification ({type(exc).__name__}: {exc}); "
            "use another `out` folder or delete it."
        ) from None
    if not isinstance(spec, dict) or not {"task", "parameters", "points"} <= set(spec):
        raise FileFormatError(
            f"`{path}` is not a sweep specification; use another `out` folder or delete it."
        )
    return spec


def read_journal(path: Path, spec: SweepSpec, types: dict[str, str]) -> dict[int, dict]:
    """Finished rows of a journal by point index (the first of each); a torn last line is dropped.

    Raises
    ------
    FileFormatError
        If the journal is not text CSV.
    ParameterError
        If its columns are not those of `spec` (a journal without some result columns, written
        before they existed, is read with those cells None).
    """
    try:
        return _read_journal(path, spec, types)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise FileFormatError(
            f"the journal `{path}` is not a sweep journal ({type(exc).__name__}: {exc}); "
            "use another `out` folder or delete the journal."
        ) from None


def _read_journal(path: Path, spec: SweepSpec, types: dict[str, str]) -> dict[int, dict]:
    columns = spec.columns()
    done: dict[int, dict] = {}
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return done
        if header != columns and not _older_columns(header, columns):
            raise ParameterError(
                f"the journal `{path}` has columns {header}, not those of this sweep ({columns}); "
                "use another `out` folder or delete the journal."
            )
        for fields in reader:
            if len(fields) != len(header):
                continue  # a line torn by the interruption
            try:
                raw = {c: from_text(f, types[c]) for c, f in zip(header, fields)}
            except (ValueError, KeyError, TypeError):
                continue
            point = raw["point"]
            if 0 <= point < spec.n_points and point not in done:
                done[point] = normalise_row(raw, spec, types)
    return done


def _older_columns(header: list[str], columns: list[str]) -> bool:
    """Whether `header` is `columns` without some result columns: the journal of the same sweep
    written by an older phmassage, before those columns existed (their cells read as None, and
    the journal is rewritten with every column when the sweep resumes)."""
    absent = [c for c in columns if c not in header]
    return [c for c in columns if c in header] == header and set(absent) <= set(METRIC_COLUMNS)


class Journal:
    """Append-only CSV of finished rows, flushed (and fsynced) after each row."""

    def __init__(self, path: Path, columns: list[str], rows: Iterable[dict]):
        # rewrite the valid rows: no torn line stays behind
        write_csv(path, columns, rows, tmp=path.with_suffix(".tmp"))
        self.columns = columns
        self._fh = path.open("a", newline="")
        self._writer = csv.writer(self._fh)

    def append(self, row: dict) -> None:
        """Write `row` and push it to the disk before returning."""
        self._writer.writerow([to_text(row[c]) for c in self.columns])
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close the file (every appended row is already on the disk)."""
        self._fh.close()
