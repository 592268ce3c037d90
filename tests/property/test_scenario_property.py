"""Any parameter set through ``build_scenario`` + 0.2 s of simulation + analysis: a result or a library error.

Oracle: the documented outcomes — an analysis, or a :class:`~phmassage.errors.PHMassageError`
(``ParameterError`` for a refused value or setting, ``SimulationError`` for a failed or stopped
run, …). Anything else (a ``ZeroDivisionError``, a numpy ``LinAlgError``, a ``TypeError`` from a
record fed a word) is a bug. Warnings are recorded, not raised: they are not outcomes.

Hypothesis draws a scenario, task and controller and up to four overrides among the scenario's
parameters: mostly values within two decades of the default (log-uniform), some edge values
(0, −1, NaN, ±inf, 1e300, 1e-300), some of the wrong kind (words, numeric text, booleans,
vectors of the wrong length). Each run is bounded (``max_rhs_calls``, ``timeout_s``), so a
parameter set the solver cannot handle ends as a ``SimulationError`` rather than a hang.

The default suite draws :data:`N_EXAMPLES` = 60 examples (derandomized);
``PHMASSAGE_EXHAUSTIVE=1`` draws the 1 000 of the acceptance.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phmassage.errors import PHMassageError
from phmassage.tasks.names import CONTROLLERS, SCENARIOS, TASKS
from phmassage.tasks.report import analyze
from phmassage.tasks.run import simulate_scenario
from phmassage.tasks.scenarios import build_scenario, scenario_config

N_EXAMPLES = 1000 if os.environ.get("PHMASSAGE_EXHAUSTIVE") else 60
DURATION = 0.2  # s
LIMITS = {"max_rhs_calls": 20_000, "timeout_s": 20.0}  # per run: a stuck solver is a SimulationError

EDGES = [0.0, -1.0, math.nan, math.inf, -math.inf, 1e300, 1e-300]
WRONG = ["abc", "true", "1e3", True, False, None, "1,2"]


def _parameters(scenario: str, task: str) -> dict[str, object]:
    """Dotted name → default value, for the fields a user can override (not poses or surfaces)."""
    config = scenario_config(scenario, task)
    out = {}
    for section, record in config.items():
        for name, value in vars(record).items():
            if name.startswith("_") or section == "human" and name in ("support_pose", "surface"):
                continue
            out[f"{section}.{name}"] = value
    return out


def _scalar(default):
    if isinstance(default, bool):
        return st.one_of(
            st.booleans(), st.booleans(), st.booleans(), st.sampled_from(["yes", "off", "maybe", 2, 0.5])
        )
    if isinstance(default, str):
        return st.one_of(
            st.sampled_from(["RK45", "DOP853", "Radau", "BDF", "LSODA", "network", "fd", "solver"]),
            st.sampled_from(["", "rk45", 3]),
        )
    base = abs(float(default)) if default else 1.0
    near = st.floats(-2.0, 2.0).map(lambda u: base * 10.0**u)
    return st.one_of(*[near] * 8, st.sampled_from(EDGES), st.sampled_from(WRONG))


def _value(default):
    if isinstance(default, np.ndarray) and default.ndim == 1:
        n = default.size
        scale = float(np.max(np.abs(default))) or 1.0
        vec = st.lists(st.floats(-2.0, 2.0).map(lambda u: scale * 10.0**u), min_size=n, max_size=n)
        wrong_length = st.lists(st.floats(0.1, 10.0), min_size=1, max_size=n + 2)
        return st.one_of(*[vec] * 6, _scalar(scale), wrong_length)
    if default is None:
        return st.one_of(
            st.none(), st.none(), st.floats(0.1, 10.0), st.sampled_from(EDGES), st.sampled_from(WRONG)
        )
    return _scalar(default)


@st.composite
def parameter_sets(draw):
    scenario = draw(st.sampled_from(SCENARIOS))
    task = draw(st.sampled_from(TASKS))
    controller = draw(st.sampled_from(CONTROLLERS))
    params = _parameters(scenario, task)
    names = draw(st.lists(st.sampled_from(sorted(params)), max_size=4, unique=True))
    overrides = [(name, draw(_value(params[name]))) for name in names if name != "sim.duration"]
    return scenario, task, controller, overrides


@settings(
    max_examples=N_EXAMPLES,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(parameter_sets())
def test_every_outcome_is_a_result_or_a_library_error(case):
    scenario, task, controller, overrides = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # warnings are not outcomes
        try:
            built = build_scenario(
                scenario, task, controller=controller, overrides=overrides, duration=DURATION
            )
            result = simulate_scenario(built, **LIMITS)
            analysis = analyze(built, result)
        except PHMassageError:
            return
    assert analysis.metrics["duration_s"] > 0.0
    assert np.isfinite(result.t).all() and result.t[-1] <= DURATION + 1e-12
