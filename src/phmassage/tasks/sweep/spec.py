"""The specification of a sweep: what runs (task, scenario, controller, duration) and at which points.

:func:`make_spec` checks everything it can before anything runs; :meth:`SweepSpec.to_json` is
what ``sweep.json`` holds and what a resumed sweep must match.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validation import require_choice
from ...errors import ParameterError
from ..config import apply_overrides, coerce_value, parameter_names, parse_assignment
from ..names import CONTROLLERS, SCENARIOS, TASKS
from .points import grid_points, sample_points
from .rows import METRIC_COLUMNS, plain_value

__all__ = ["SPEC_JSON", "SweepSpec", "make_spec"]

#: file name of the specification in the output folder
SPEC_JSON = "sweep.json"


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: one task, scenario and controller at numbered parameter points.

    Attributes
    ----------
    task, scenario, controller : str
    duration : float or None
        Simulated time per run, s (None: the scenario's ``sim.duration``).
    parameters : tuple of str
        The swept dotted names, one column each.
    points : tuple of tuple
        Values of `parameters` at point 0, 1, …
    fixed : tuple of (str, object)
        Overrides applied at every point (``--set``), before the swept values.
    """

    task: str
    scenario: str
    controller: str
    duration: float | None
    parameters: tuple[str, ...]
    points: tuple[tuple, ...]
    fixed: tuple[tuple[str, object], ...] = ()

    @property
    def n_points(self) -> int:
        """Number of points."""
        return len(self.points)

    def overrides(self, point: int) -> list[tuple[str, object]]:
        """The override list of point `point`: the fixed ones, then the swept values."""
        return [*self.fixed, *zip(self.parameters, self.points[point])]

    def columns(self) -> list[str]:
        """Column order of the table: ``point``, the swept parameters, :data:`METRIC_COLUMNS`."""
        return ["point", *self.parameters, *METRIC_COLUMNS]

    def to_json(self) -> dict:
        """The specification as plain JSON values (written to ``sweep.json``; resume checks it)."""
        return {
            "task": self.task,
            "scenario": self.scenario,
            "controller": self.controller,
            "duration": self.duration,
            "parameters": list(self.parameters),
            "points": [[plain_value(v) for v in p] for p in self.points],
            "fixed": [[n, plain_value(v)] for n, v in self.fixed],
        }


def make_spec(
    task: str = "pressing",
    scenario: str = "lying",
    *,
    controller: str = "A",
    duration: float | None = None,
    grid=None,
    sample=None,
    n: int | None = None,
    seed: int = 0,
    method: str = "lhs",
    fixed=(),
) -> SweepSpec:
    """Build and check a :class:`SweepSpec` before anything runs.

    Parameters
    ----------
    task, scenario, controller : str
        As :func:`~phmassage.tasks.scenarios.build_scenario`.
    duration : float or None
        Simulated time per run, s.
    grid : mapping or sequence of (name, values), optional
        Cartesian grid (:func:`grid_points`); exclusive with `sample`.
    sample : mapping or sequence of (name, (lo, hi[, "log"])), optional
        Ranges to sample (:func:`sample_points`) with `n`, `seed`, `method`.
    n, seed, method
        See :func:`sample_points`.
    fixed : iterable of (name, value) or "name=value" strings
        Overrides applied at every point.

    Raises
    ------
    ParameterError
        For a bad task, scenario, controller or duration; an unknown parameter name (swept or
        fixed; with close matches, the message of :func:`~phmassage.tasks.config.apply_overrides`);
        a fixed value its record refuses; neither or both of `grid` and `sample`; `n` with
        `grid`; a value repeated in a grid; a swept value that does not parse as its parameter
        (a word for a number); a point that ``phmassage run --set`` would refuse before building
        (a value its record refuses, such as a negative or NaN stiffness, or a setting the
        plausibility rules refuse), naming the point. What only the build can tell (a site out
        of the arm's reach, controller gains the contraction check refuses) fails only its own
        point.
    """
    from ..scenarios import scenario_config

    require_choice("task", task, TASKS)
    require_choice("scenario", scenario, SCENARIOS)
    require_choice("controller", controller, CONTROLLERS)
    if duration is not None:
        duration = float(duration)
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError(f"`duration` must be positive and finite; got {duration!r}.")
    if (grid is None) == (sample is None):
        raise ParameterError("give exactly one of `grid` and `sample`.")
    if grid is not None:
        if n is not None:
            raise ParameterError(
                f"`n` = {n!r} is the number of points of a `sample`; a `grid` has as many points as "
                "its values make (leave `n` out)."
            )
        names, points = grid_points(grid)
    else:
        if n is None:
            raise ParameterError("`n` (number of sample points) is required with `sample`.")
        names, points = sample_points(sample, n, seed=seed, method=method)
    fixed_items = tuple(parse_assignment(f) if isinstance(f, str) else tuple(f) for f in fixed)
    clash = set(names) & {name for name, _ in fixed_items}
    if clash:
        raise ParameterError(f"{', '.join(f'`{c}`' for c in sorted(clash))} both swept and fixed (`--set`).")
    if duration is not None and "sim.duration" in {*names, *(n for n, _ in fixed_items)}:
        raise ParameterError("the duration is given twice: `duration` and `sim.duration`; give one.")
    # the scenario config once: names are checked (with close matches) and fixed values validated
    config = apply_overrides(scenario_config(scenario, task), fixed_items)
    known = set(parameter_names(config))
    defaults = [(name, _default(config, name) if name in known else None) for name in names]
    apply_overrides(config, defaults)  # unknown names: ParameterError with close matches
    spec = SweepSpec(
        task=task,
        scenario=scenario,
        controller=controller,
        duration=duration,
        parameters=tuple(names),
        points=_typed_points(names, points, config),
        fixed=fixed_items,
    )
    _check_points(spec)
    return spec


def _check_points(spec: SweepSpec) -> None:
    """Configure every point as ``phmassage run --set`` does (:func:`~phmassage.tasks.scenarios.configure`:
    the records' validation, the preload, the plausibility rules), before any point runs.

    The warnings are left to each point's run (its ``warnings`` column).

    Raises
    ------
    ParameterError
        For the first point refused, naming the point and its swept values.
    """
    import warnings

    from ...errors import PHMassageWarning
    from ..scenarios import configure

    for i, values in enumerate(spec.points):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PHMassageWarning)
                configure(
                    spec.scenario,
                    spec.task,
                    controller=spec.controller,
                    overrides=spec.overrides(i),
                    duration=spec.duration,
                )
        except ParameterError as exc:
            at = ", ".join(f"`{n}` = {v!r}" for n, v in zip(spec.parameters, values))
            raise ParameterError(f"point {i} ({at}) is refused: {exc}") from None


def _default(config, name: str):
    section, fieldname = name.split(".", 1)
    return getattr(config[section], fieldname)


def _typed_points(names, points, config) -> tuple[tuple, ...]:
    """Every swept value typed by its parameter (:func:`~phmassage.tasks.config.coerce_value`).

    A value that does not parse as its parameter (a word for a number, 0.4 for a boolean, three
    entries for a four-joint vector) is refused here, before any point runs; a value that parses
    but that its record refuses (a negative stiffness) is refused by :func:`_check_points`. A number
    for a vector parameter stays one number (every entry takes it).
    """
    typed: dict[tuple[int, str], object] = {}
    out = []
    for p in points:
        row = []
        for j, (name, value) in enumerate(zip(names, p)):
            key = (j, repr(value))
            if key not in typed:
                current = _default(config, name)
                try:
                    v = coerce_value(name, value, current)
                except ParameterError as exc:
                    raise ParameterError(f"a swept value of `{name}` does not parse: {exc}") from None
                one = isinstance(value, str) and "," not in value or isinstance(value, int | float)
                if isinstance(current, np.ndarray) and one:
                    v = float(np.asarray(v).flat[0])
                typed[key] = plain_value(v)
            row.append(typed[key])
        out.append(tuple(row))
    return tuple(out)
