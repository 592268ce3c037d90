"""Test helpers: assertions that print both operands, finite differences."""

from __future__ import annotations

import numpy as np


def assert_close(actual, expected, *, rtol: float = 0.0, atol: float = 0.0, what: str = "value"):
    """Assert |actual − expected| ≤ atol + rtol·|expected| elementwise, printing both on failure."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    err = np.abs(a - e)
    bound = atol + rtol * np.abs(e)
    if not np.all(err <= bound):
        i = np.unravel_index(np.argmax(err - bound), err.shape) if err.ndim else ()
        raise AssertionError(
            f"{what}: max error {np.max(err):.3e} exceeds tolerance (rtol={rtol:g}, atol={atol:g}) "
            f"at index {i}\nactual:\n{a}\nexpected:\n{e}"
        )


def finite_difference_gradient(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference gradient of a scalar function f at x."""
    x = np.asarray(x, dtype=float)
    g = np.zeros_like(x)
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        g[i] = (f(x + dx) - f(x - dx)) / (2 * h)
    return g


def finite_difference_jacobian(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of a vector function f at x, shape (m, n)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        cols.append((np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * h))
    return np.stack(cols, axis=-1)


#: The report.json keys the tasks issue names (public API; spelled here, not imported from the library).
REPORT_KEYS = (
    "task",
    "scenario",
    "controller",
    "duration_s",
    "peak_normal_force_N",
    "mean_normal_force_N",
    "contact_fraction",
    "energy_dissipated_J",
    "ledger_residual_max_J",
    "ledger_residual_rel",
    "wall_time_s",
    "coupled_stable",
    "evidence",
)
