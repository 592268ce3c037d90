"""The points of a sweep: a Cartesian grid or a seeded sample, and their command-line forms.

Either way the points are deterministic and numbered ``point = 0, 1, …``: the grid in
:func:`itertools.product` order (first name varies slowest), the sample from
``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..._validation import require_choice
from ...errors import ParameterError
from ..config import parse_value
from ..names import SAMPLINGS

__all__ = ["grid_points", "sample_points", "parse_grid", "parse_sample"]


def grid_points(grid: Mapping[str, Sequence] | Sequence[tuple[str, Sequence]]):
    """The full Cartesian product of per-parameter values, first name varying slowest.

    Parameters
    ----------
    grid : mapping or sequence of (name, values)
        Dotted parameter name → the values it takes, in order.

    Returns
    -------
    names : tuple of str
    points : list of tuple
        One tuple of values per point, in :func:`itertools.product` order.

    Raises
    ------
    ParameterError
        If a name repeats, has no values or gives a value twice.

    Examples
    --------
    >>> grid_points({"tissue.stiffness": [1e3, 2e3], "tissue.exponent": [1.5]})
    (('tissue.stiffness', 'tissue.exponent'), [(1000.0, 1.5), (2000.0, 1.5)])
    """
    items = list(grid.items()) if isinstance(grid, Mapping) else [tuple(i) for i in grid]
    names = tuple(name for name, _ in items)
    _require_distinct("grid", names)
    for name, values in items:
        if len(values) == 0:
            raise ParameterError(f"`grid` entry `{name}` has no values.")
        shown = [repr(v) for v in values]
        twice = next((v for i, v in enumerate(shown) if v in shown[:i]), None)
        if twice is not None:
            raise ParameterError(
                f"`grid` entry `{name}` gives the value {twice} twice; a grid point runs once."
            )
    return names, [tuple(p) for p in itertools.product(*(list(v) for _, v in items))]


def sample_points(
    ranges: Mapping[str, tuple] | Sequence[tuple],
    n: int,
    *,
    seed: int = 0,
    method: str = "lhs",
):
    """`n` points drawn from per-parameter ranges with ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    ranges : mapping or sequence of (name, (lo, hi)) or (name, (lo, hi, "log"))
        Bounds of each dotted parameter; ``"log"`` samples uniformly in log(value)
        (``0 < lo``).
    n : int
        Number of points, ≥ 1.
    seed : int
        Seed of the generator; the same seed gives the same points.
    method : {"lhs", "uniform"}
        Latin hypercube (one point per stratum of width 1/n in every dimension, strata paired by
        independent permutations) or independent uniform draws.

    Returns
    -------
    names : tuple of str
    points : list of tuple of float

    Raises
    ------
    ParameterError
        For ``n < 1``, an unknown method, a repeated name or bad bounds.

    Examples
    --------
    >>> names, pts = sample_points({"human.mass": (10.0, 20.0)}, 4, seed=1)
    >>> sorted(int(p[0] // 2.5) for p in pts)  # one point in each quarter of [10, 20]
    [4, 5, 6, 7]
    """
    require_choice("method", method, SAMPLINGS)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"`n` must be a positive integer; got {n!r}.")
    items = list(ranges.items()) if isinstance(ranges, Mapping) else [tuple(i) for i in ranges]
    names = tuple(name for name, _ in items)
    _require_distinct("sample", names)
    bounds = []
    for name, rng_ in items:
        lo, hi, *rest = tuple(rng_)
        is_log = bool(rest) and rest[0] == "log"
        if rest and not is_log:
            raise ParameterError(f"`sample` entry `{name}`: the third field must be 'log'; got {rest[0]!r}.")
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ParameterError(f"`sample` entry `{name}` needs finite lo ≤ hi; got {lo!r}:{hi!r}.")
        if is_log and lo <= 0.0:
            raise ParameterError(f"`sample` entry `{name}` on a log scale needs lo > 0; got {lo!r}.")
        bounds.append((lo, hi, is_log))
    rng = np.random.default_rng(seed)
    d = len(bounds)
    if method == "lhs":
        u = np.empty((n, d))
        for j in range(d):
            u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    else:
        u = rng.random((n, d))
    cols = []
    for j, (lo, hi, is_log) in enumerate(bounds):
        if is_log:
            cols.append(np.exp(np.log(lo) + u[:, j] * (np.log(hi) - np.log(lo))))
        else:
            cols.append(lo + u[:, j] * (hi - lo))
    return names, [tuple(float(c[i]) for c in cols) for i in range(n)]


def parse_grid(text: str) -> tuple[str, list]:
    """Parse ``"name=v1,v2,..."`` (values as ``--set`` parses them) or ``"name=lo:hi:n"`` (linspace).

    Examples
    --------
    >>> parse_grid("tissue.stiffness=1e3,2e3")
    ('tissue.stiffness', [1000.0, 2000.0])
    >>> parse_grid("human.mass=10:20:3")
    ('human.mass', [10.0, 15.0, 20.0])
    """
    name, values = _split("grid", text)
    if ":" in values and "," not in values:
        parts = values.split(":")
        try:
            lo, hi, k = float(parts[0]), float(parts[1]), int(parts[2])
            if len(parts) != 3 or k < 1:
                raise ValueError
        except (ValueError, IndexError):
            raise ParameterError(f"`--grid` takes name=v1,v2,... or name=lo:hi:n; got {text!r}.") from None
        return name, [float(v) for v in np.linspace(lo, hi, k)]
    out = []
    for part in values.split(","):
        if part.strip():
            v = parse_value(part)
            out.append(float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
    if not out:
        raise ParameterError(f"`--grid` entry `{name}` has no values; got {text!r}.")
    return name, out


def parse_sample(text: str) -> tuple[str, tuple]:
    """Parse ``"name=lo:hi"`` or ``"name=lo:hi:log"``.

    Examples
    --------
    >>> parse_sample("tissue.stiffness=1e3:1e4:log")
    ('tissue.stiffness', (1000.0, 10000.0, 'log'))
    """
    name, values = _split("sample", text)
    parts = [p.strip() for p in values.split(":")]
    try:
        if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
            raise ValueError
        bounds = (float(parts[0]), float(parts[1]), *parts[2:])
    except ValueError:
        raise ParameterError(f"`--sample` takes name=lo:hi or name=lo:hi:log; got {text!r}.") from None
    return name, bounds


def _split(option: str, text: str) -> tuple[str, str]:
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise ParameterError(f"`--{option}` takes name=values; got {text!r}.")
    name, values = text.split("=", 1)
    return name.strip(), values


def _require_distinct(option: str, names: Sequence[str]) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise ParameterError(f"`{option}` names `{name}` twice.")
        seen.add(name)
    if not names:
        raise ParameterError(f"`{option}` needs at least one parameter.")
