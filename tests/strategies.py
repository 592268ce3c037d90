"""Shared hypothesis strategies: rotations, poses, twists, PSD and skew matrices.

Every strategy draws bounded, finite floats; rotations deliberately include angles near 0 and
near π, where the Lie-group formulas switch branch (PHYSICS.md §1).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from phmassage.lie import exp3
from tests.helpers import pose

__all__ = [
    "vectors",
    "unit_vectors",
    "rotation_angles",
    "rotation_vectors",
    "rotations",
    "poses",
    "twists",
    "wrenches",
    "skew_matrices",
    "psd_matrices",
]


def vectors(n: int, scale: float = 1.0):
    """Float vectors of length n with entries in [−scale, scale]."""
    return hnp.arrays(
        np.float64, (n,), elements=st.floats(-scale, scale, allow_nan=False, allow_infinity=False)
    )


def unit_vectors(n: int = 3):
    """Unit vectors of length n (drawn from the cube, rejecting those too short to normalize)."""
    return vectors(n).filter(lambda x: float(x @ x) > 1e-6).map(lambda x: x / math.sqrt(float(x @ x)))


def rotation_angles():
    """Angles in [0, π]: tiny (series branch), near π (the robust-log branch) and generic ones."""
    return st.one_of(
        st.just(0.0),
        st.floats(0.0, 1e-2),
        st.floats(1e-12, 1e-6),
        st.floats(math.pi - 1e-6, math.pi),
        st.just(math.pi),
        st.floats(0.0, math.pi),
    )


def rotation_vectors():
    """Rotation vectors θu with θ from :func:`rotation_angles`."""
    return st.builds(lambda u, t: t * u, unit_vectors(3), rotation_angles())


def rotations():
    """Rotation matrices exp3(θu)."""
    return rotation_vectors().map(exp3)


def poses(translation_scale: float = 1.0):
    """Homogeneous transforms with a rotation from :func:`rotations` and a bounded translation."""
    return st.builds(pose, rotations(), vectors(3, translation_scale))


def twists(scale: float = 1.0):
    """Twists (v, ω), linear first, entries in [−scale, scale]."""
    return vectors(6, scale)


def wrenches(scale: float = 1.0):
    """Wrenches (f, τ), entries in [−scale, scale]."""
    return vectors(6, scale)


def skew_matrices(n: int, scale: float = 1.0):
    """Skew-symmetric n×n matrices A − Aᵀ."""
    return hnp.arrays(np.float64, (n, n), elements=st.floats(-scale, scale)).map(lambda A: A - A.T)


def psd_matrices(n: int, rank: int | None = None, scale: float = 1.0):
    """Symmetric positive semidefinite n×n matrices B Bᵀ with B of shape (n, rank)."""
    k = n if rank is None else rank
    return hnp.arrays(np.float64, (n, k), elements=st.floats(-scale, scale)).map(lambda B: B @ B.T)
