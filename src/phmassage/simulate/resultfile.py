"""The ``.npz`` file of a :class:`~phmassage.simulate.result.SimulationResult`: written, read back, verified.

:meth:`SimulationResult.save <phmassage.simulate.result.SimulationResult.save>` writes the arrays
``t`` (N,), ``x`` (N, n), ``mode`` (N, k), ``ledger`` (N, lines), ``residual`` (N,) (the ledger
residual as computed when the run ended) and ``meta`` (one JSON string: the layout, the switched
components and their modes, the events, counters, status, message, method, ledger line names).

:func:`read_result` reads one back and believes nothing it has not checked: a file that is not
such an archive, a missing or extra-typed array, a pickled object (never unpickled: the arrays are
loaded with ``allow_pickle=False``), shapes that disagree with the layout, times that are not
finite or go backwards, modes outside their names, events outside the run, a ledger whose
residual recomputed from its stored lines differs from the stored residual (damaged or
falsified) — each is one :class:`~phmassage.errors.FileFormatError` naming the file and what is
wrong, never a bare numpy, zip or JSON exception. A file that cannot be opened at all (missing,
no permission) is a :class:`~phmassage.errors.ResourceError`.
"""

from __future__ import annotations

import json
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import FileFormatError, ParameterError, ResourceError
from .ledger import LINE_SIGNS

__all__ = ["ResultArrays", "read_result", "result_path", "writing", "RESIDUAL_TOLERANCE"]

#: the recomputed residual must match the stored one to this, relative to the energy moved
#: (both come from the same lines by the same sums: in practice they agree to round-off)
RESIDUAL_TOLERANCE = 1e-9

_ARRAYS = ("t", "x", "mode", "ledger", "meta")
_META = {
    "layout": list,
    "switched_components": list,
    "mode_names": dict,
    "events": list,
    "stats": dict,
    "status": int,
    "message": str,
    "method": str,
    "ledger_lines": list,
}


class ResultArrays(NamedTuple):
    """What :func:`read_result` verified: the arrays and the parsed ``meta``."""

    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    ledger: np.ndarray
    residual: np.ndarray | None  # None in files written before it was stored
    meta: dict


#: the first bytes of a zip archive (an .npz), of an empty one, and of a single .npy array
_MAGIC = (b"PK\x03\x04", b"PK\x05\x06", b"\x93NUMPY")


def result_path(path) -> Path:
    """The file a result named `path` is written to and read from: `path` if it ends in ``.npz``,
    `path` + ``.npz`` if it has no suffix (as numpy's ``savez`` does); any other suffix is refused.

    >>> str(result_path("out/run")), str(result_path("out/run.npz"))
    ('out/run.npz', 'out/run.npz')
    >>> result_path("out/run.csv")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    phmassage.errors.ParameterError: `path` must end in .npz (or have no suffix, ...); got 'out/run.csv'. ...
    """
    p = Path(path)
    if p.suffix == ".npz":
        return p
    if p.suffix == "":
        return p.with_name(p.name + ".npz")
    raise ParameterError(
        f"`path` must end in .npz (or have no suffix, then .npz is added); got {str(path)!r}. "
        "Hint: `to_csv` writes a CSV table."
    )


@contextmanager
def writing(path, what: str):
    """Around the writing of the file `path` (the ``what``, e.g. ``"result"``): its missing parent
    folders are created first (as the CLI's ``--out`` does), and an ``OSError`` (a parent that is a
    file, no permission, `path` a folder, a full disk) becomes a
    :class:`~phmassage.errors.ResourceError` naming `path`.  Yields `path` as a ``Path``.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield path
    except ResourceError:
        raise
    except OSError as exc:
        raise ResourceError(f"cannot write the {what} `{path}`: {exc}") from exc


def _bad(path, what: str) -> FileFormatError:
    return FileFormatError(f"`{path}` is not a valid phmassage result: {what}.")


def _load_arrays(path) -> dict:
    try:
        with open(path, "rb") as fh:  # our handle: closed whatever numpy or zipfile make of the bytes
            head = fh.read(6)
            if not head.startswith(_MAGIC):  # numpy would take any other bytes for a pickle
                raise _bad(path, f"not an .npz archive (it starts with {head!r})")
            fh.seek(0)
            data = np.load(fh, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise _bad(path, "a single .npy array, not an .npz archive")
            with data:
                names = set(data.files)
                missing = [a for a in _ARRAYS if a not in names]
                if missing:
                    has = ", ".join(sorted(names)) or "nothing"
                    raise _bad(path, f"missing {', '.join(missing)} (has {has})")
                wanted = (*_ARRAYS, *(["residual"] if "residual" in names else []))
                return {name: data[name] for name in wanted}
    except FileFormatError:
        raise
    except (FileNotFoundError, PermissionError, IsADirectoryError) as exc:
        raise ResourceError(f"cannot read the result `{path}`: {exc}") from None
    except ValueError as exc:
        if "pickle" in str(exc):
            raise _bad(path, "it holds pickled objects (never loaded)") from None
        raise _bad(path, f"{exc}") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:  # truncated, not a zip, a bad member
        raise _bad(path, f"not a readable .npz archive ({type(exc).__name__}: {exc})") from None


def _meta(path, raw) -> dict:
    if raw.dtype.kind != "U" or raw.ndim != 0:
        raise _bad(path, f"`meta` must be one JSON string; got {raw.dtype} of shape {raw.shape}")
    try:
        meta = json.loads(str(raw))
    except ValueError as exc:
        raise _bad(path, f"`meta` is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise _bad(path, "`meta` is not a JSON object")
    for key, kind in _META.items():
        if key not in meta:
            raise _bad(path, f"`meta` lacks `{key}`")
        if not isinstance(meta[key], kind) or (kind is int and isinstance(meta[key], bool)):
            raise _bad(path, f"`meta.{key}` must be {kind.__name__}; got {type(meta[key]).__name__}")
    for entry in meta["layout"]:
        ok = (
            isinstance(entry, list)
            and len(entry) == 2
            and isinstance(entry[0], str)
            and isinstance(entry[1], int)
            and not isinstance(entry[1], bool)
            and entry[1] > 0
        )
        if not ok:
            raise _bad(path, f"`meta.layout` entries must be [name, size > 0]; got {entry!r}")
    for line in meta["ledger_lines"]:
        if not isinstance(line, str) or line.split(".", 1)[0] not in LINE_SIGNS:
            raise _bad(path, f"unknown ledger line {line!r}")
    for c in meta["switched_components"]:
        names = meta["mode_names"].get(c) if isinstance(c, str) else None
        if not isinstance(names, list) or not names:
            raise _bad(path, f"switched component {c!r} has no mode names")
    return meta


def _numeric(path, name: str, arr: np.ndarray, ndim: int, kinds: str = "fiu") -> np.ndarray:
    if arr.dtype.kind not in kinds:
        raise _bad(path, f"`{name}` must hold numbers; got dtype {arr.dtype}")
    if arr.ndim != ndim:
        raise _bad(
            path, f"`{name}` must have {ndim} dimension{'s' if ndim > 1 else ''}; got shape {arr.shape}"
        )
    return arr


def _check_ledger(path, meta, t, ledger, residual) -> None:
    """The residual recomputed from the lines (storage from its first value) against the stored one."""
    total = np.zeros_like(t)
    scale = 1.0
    for i, line in enumerate(meta["ledger_lines"]):
        v = ledger[:, i]
        sign = LINE_SIGNS[line.split(".", 1)[0]]
        c = sign * (v - v[0]) if line.startswith("storage.") else sign * v
        total = total + c
        if np.all(np.isfinite(c)) and c.size:
            scale = max(scale, float(np.max(np.abs(c))))
    if residual is None:
        return
    diff = np.abs(total - residual)
    if not np.all(np.isfinite(residual)) and meta["status"] >= 0:
        raise _bad(path, "the stored ledger residual is not finite")
    finite = np.isfinite(diff)
    if np.any(diff[finite] > RESIDUAL_TOLERANCE * scale):
        k = int(np.argmax(np.where(finite, diff, -np.inf)))
        raise _bad(
            path,
            f"its ledger does not add up: the residual recomputed from the stored lines is "
            f"{total[k]:.3e} J at t = {t[k]:.6g} s, the stored one {residual[k]:.3e} J "
            "(the lines were changed or damaged)",
        )


def read_result(path) -> ResultArrays:
    """Read and verify the result file :func:`result_path` gives for `path` (module docstring).

    Raises
    ------
    FileFormatError
        For anything that is not a valid result written by ``SimulationResult.save``.
    ResourceError
        If the file cannot be opened (missing, no permission).
    ParameterError
        A `path` whose suffix is neither ``.npz`` nor absent (:func:`result_path`).
    """
    path = result_path(path)
    data = _load_arrays(path)
    meta = _meta(path, data["meta"])
    t = _numeric(path, "t", data["t"], 1)
    x = _numeric(path, "x", data["x"], 2)
    mode = _numeric(path, "mode", data["mode"], 2, "iu")
    ledger = _numeric(path, "ledger", data["ledger"], 2)
    residual = _numeric(path, "residual", data["residual"], 1) if "residual" in data else None
    n_t = t.shape[0]
    n_x = sum(size for _, size in meta["layout"])
    k = len(meta["switched_components"])
    lines = len(meta["ledger_lines"])
    for name, arr, want in (
        ("x", x, (n_t, n_x)),
        ("mode", mode, (n_t, k)),
        ("ledger", ledger, (n_t, lines)),
        *((("residual", residual, (n_t,)),) if residual is not None else ()),
    ):
        if arr.shape != want:
            raise _bad(
                path,
                f"`{name}` has shape {arr.shape}, but {n_t} times and the layout ({n_x} state entries, "
                f"{k} switched components, {lines} ledger lines) make {want}",
            )
    if n_t == 0:
        raise _bad(path, "it has no samples")
    if not np.all(np.isfinite(t)):
        raise _bad(path, f"{int(np.sum(~np.isfinite(t)))} of its {n_t} times are not finite")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0])
        raise _bad(path, f"its times go backwards: t[{i}] = {t[i]:.6g} s, t[{i + 1}] = {t[i + 1]:.6g} s")
    if meta["status"] >= 0:
        for name, arr in (("x", x), ("ledger", ledger)):
            if not np.all(np.isfinite(arr)):
                raise _bad(path, f"`{name}` is not finite in a run that did not fail")
    for j, c in enumerate(meta["switched_components"]):
        n_modes = len(meta["mode_names"][c])
        if mode.size and (mode[:, j].min() < 0 or mode[:, j].max() >= n_modes):
            raise _bad(path, f"the modes of `{c}` leave 0..{n_modes - 1}")
    for ev in meta["events"]:
        te = ev.get("time") if isinstance(ev, dict) else None
        if not isinstance(te, int | float) or not (t[0] <= te <= t[-1]):
            raise _bad(path, f"an event lies outside the run [{t[0]:.6g}, {t[-1]:.6g}] s: {ev!r}")
    _check_ledger(path, meta, t, ledger, residual)
    return ResultArrays(
        t.astype(float), x.astype(float), mode.astype(int), ledger.astype(float), residual, meta
    )
