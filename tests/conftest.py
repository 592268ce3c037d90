"""Shared fixtures: a seeded generator, the bundled arm (plain and with friction), hypothesis profiles."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from tests.helpers import friction_arm

settings.register_profile(
    "ci", derandomize=True, max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", max_examples=100, deadline=None, derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every random draw in the suite is reproducible."""
    return np.random.default_rng(20261213)


@pytest.fixture(scope="module")
def arm():
    """The bundled 4-DOF arm, one per test module (a module may define its own ``arm``)."""
    from phmassage.components.arm import FlexibleJointArm

    return FlexibleJointArm.bundled()


@pytest.fixture(scope="module")
def arm_friction():
    """The bundled arm with motor friction (:func:`tests.helpers.friction_arm`), one per module."""
    return friction_arm()
