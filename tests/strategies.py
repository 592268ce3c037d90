"""Shared hypothesis strategies: rotations, poses, twists, PSD and skew matrices.

The implementations are public in :mod:`phmassage.testing.strategies` (one copy); this module
keeps the names the property tests import.
"""

from __future__ import annotations

from phmassage.testing.strategies import (
    poses,
    psd_matrices,
    rotation_angles,
    rotation_vectors,
    rotations,
    skew_matrices,
    twists,
    unit_vectors,
    vectors,
    wrenches,
)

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
