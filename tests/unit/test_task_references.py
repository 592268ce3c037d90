"""Massage reference motions: closed forms of PHYSICS.md §9.5 and derivative consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.contact.surfaces import Capsule, Sphere
from phmassage.errors import ParameterError
from phmassage.tasks.references import TASKS, MassageMotion, PressingParams, smoothstep
from phmassage.tasks.scenarios import SimulationParams, SiteParams


def _motion(task, ramp=0.7):
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.1, -0.1]
    return MassageMotion(task, T_ws=T, head_radius=0.02, start=[0.4, 0.1, 0.0], ramp_time=ramp)


@pytest.mark.parametrize("task", TASKS)
def test_velocity_is_the_derivative_of_position(task):
    """Oracle: central finite differences of x_d(t), across the ramp and after it."""
    m = _motion(task)
    for t in [0.0, 0.1, 0.35, 0.69, 0.9, 1.7, 3.3]:
        h = 1e-6
        fd = (m.position(t + h) - m.position(max(t - h, 0.0))) / (h + min(h, t))
        assert_close(m.velocity(t), fd, atol=1e-7, what=f"{task} velocity at t={t}")


def test_starts_at_rest_and_closed_form_after_ramp():
    m = _motion("pressing")
    assert_close(m.position(0.0), m.start, atol=1e-15)
    assert_close(m.velocity(0.0), np.zeros(3), atol=1e-15)
    p = PressingParams()
    t = 2.3
    depth = p.preload + p.amplitude * (1 - math.cos(2 * math.pi * p.frequency * t)) / 2
    assert_close(m.position(t), [0.4, 0.1, -0.1 + 0.02 - depth], atol=1e-15)


def test_smoothstep_derivatives():
    for tau in [0.1, 0.3, 0.77]:
        h = 1e-6
        s, ds, dds = smoothstep(tau)
        assert abs(ds - (smoothstep(tau + h)[0] - smoothstep(tau - h)[0]) / (2 * h)) < 1e-8
        assert abs(dds - (smoothstep(tau + h)[1] - smoothstep(tau - h)[1]) / (2 * h)) < 1e-6


def test_bad_input():
    with pytest.raises(ParameterError, match="`frequency`"):
        PressingParams(frequency=0.0)
    with pytest.raises(ParameterError, match="`task`"):
        MassageMotion("stroking", T_ws=np.eye(4), head_radius=0.02, start=[0, 0, 0])
    with pytest.raises(ParameterError, match="`params`"):
        MassageMotion("kneading", PressingParams(), T_ws=np.eye(4), head_radius=0.02, start=[0, 0, 0])


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda v: PressingParams(frequency=v), "frequency"),
        (lambda v: PressingParams(preload=v), "preload"),
        (lambda v: SimulationParams(rtol=v), "rtol"),
        (lambda v: SiteParams(target_force=v), "target_force"),
        (lambda v: Sphere(v), "radius"),
        (lambda v: Capsule(0.1, v), "half_length"),
    ],
)
def test_scalar_parameters_refuse_one_entry_arrays(make, name):
    """Oracle: the fields' docs (a float each: Hz, m, a tolerance, N): a one-entry list is refused
    naming the field, while the number it holds is accepted (before: the list passed the check)."""
    make(0.5)
    with pytest.raises(ParameterError, match=f"`{name}` must be a number; got"):
        make([0.5])
