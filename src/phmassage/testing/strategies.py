"""Hypothesis strategies for phmassage: geometry, states and inputs of components, parameter records.

Needs hypothesis (``pip install hypothesis``; :mod:`phmassage.testing` itself does not).  Every
strategy draws bounded, finite floats; rotations deliberately include angles near 0 and near π,
where the Lie-group formulas switch branch.  The parameter records cover the physical ranges of
docs/physics.md §9 (tissue, support, arm, friction, tank).

Examples
--------
>>> from hypothesis import given
>>> from phmassage.components.linear import Mass
>>> from phmassage.testing import assert_power_balance
>>> @given(points(Mass(2.0)))
... def test_mass(point):
...     assert_power_balance(Mass(2.0), *point)
>>> test_mass()
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ..lie import exp3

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
    "states",
    "inputs",
    "points",
    "hunt_crossley_params",
    "kelvin_voigt_params",
    "tangential_tissue_params",
    "kinetic_friction_params",
    "human_params",
    "arm_params",
    "tank_params",
]


# ------------------------------------------------------------------------------------------ geometry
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

    def build(R, p):
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        return T

    return st.builds(build, rotations(), vectors(3, translation_scale))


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


# ------------------------------------------------------------------------------------------ components
def states(component, scale: float = 1.0):
    """States of `component`: ``default_state()`` plus entries in [−scale, scale]."""
    x0 = np.asarray(component.default_state(), dtype=float)
    return vectors(x0.size, scale).map(lambda d: x0 + d)


def inputs(component, scale: float = 1.0):
    """Stacked port inputs of `component`, entries in [−scale, scale]."""
    return vectors(component.n_inputs, scale)


def points(component, state_scale: float = 1.0, input_scale: float = 1.0):
    """``(x, u)`` pairs of :func:`states` and :func:`inputs` (arguments of ``assert_power_balance``)."""
    return st.tuples(states(component, state_scale), inputs(component, input_scale))


# ------------------------------------------------------------------------------------------ records
def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def hunt_crossley_params():
    """:class:`~phmassage.components.tissue.HuntCrossleyParams`: k 1e3–1e4 N/mⁿ, n 1–2, α = λ/k 0–5 s/m."""
    from ..components.tissue import HuntCrossleyParams

    return st.builds(
        lambda k, n, a: HuntCrossleyParams.from_alpha(stiffness=k, exponent=n, alpha=a),
        _floats(1e3, 1e4),
        _floats(1.0, 2.0),
        _floats(0.0, 5.0),
    )


def kelvin_voigt_params():
    """:class:`~phmassage.components.tissue.KelvinVoigtParams`: k 1e2–1e4 N/m, c 0–50 N·s/m."""
    from ..components.tissue import KelvinVoigtParams

    return st.builds(KelvinVoigtParams, stiffness=_floats(1e2, 1e4), damping=_floats(0.0, 50.0))


def tangential_tissue_params():
    """:class:`~phmassage.components.springs.TangentialTissueParams`: k_t 1e2–1e4 N/m, μ 0.05–0.8."""
    from ..components.springs import TangentialTissueParams

    return st.builds(
        TangentialTissueParams,
        tangential_stiffness=_floats(1e2, 1e4),
        friction_coefficient=_floats(0.05, 0.8),
        contact_radius=_floats(0.005, 0.02),
        velocity_regularization=_floats(1e-4, 1e-2),
        force_regularization=_floats(0.01, 0.2),
    )


def kinetic_friction_params():
    """:class:`~phmassage.components.springs.KineticFrictionParams`: μ 0–0.8, r_c 5–20 mm, ε_v 0.1–10 mm/s."""
    from ..components.springs import KineticFrictionParams

    return st.builds(
        KineticFrictionParams,
        friction_coefficient=_floats(0.0, 0.8),
        contact_radius=_floats(0.005, 0.02),
        velocity_regularization=_floats(1e-4, 1e-2),
    )


def human_params(rotational: bool = False):
    """:class:`~phmassage.components.human.HumanParams` of the §9.3 ranges (flat surface, rest pose at 0).

    Mass 10–50 kg, support stiffness 1e3–4e4 N/m and damping 0–500 N·s/m per axis; with
    `rotational`, a diagonal inertia 0.5–2 kg·m² and a rotational stiffness 100–300 N·m/rad.
    """
    from ..components.human import HumanParams

    def build(m, k, c, inertia, kr):
        extra = {"rotational_inertia": inertia, "rotational_stiffness": kr} if rotational else {}
        return HumanParams(mass=m, stiffness=k, damping=c, support_pose=np.eye(4), **extra)

    return st.builds(
        build,
        _floats(10.0, 50.0),
        hnp.arrays(np.float64, (3,), elements=_floats(1e3, 4e4)),
        hnp.arrays(np.float64, (3,), elements=_floats(0.0, 500.0)),
        hnp.arrays(np.float64, (3,), elements=_floats(0.5, 2.0)),
        _floats(100.0, 300.0),
    )


def arm_params(n_joints: int = 4, head_frame: str = "massage_head"):
    """:class:`~phmassage.components.arm.ArmParams` of the §9.1 ranges for `n_joints` joints.

    K 100–1000 N·m/rad, B 0.05–0.5 kg·m², D_j 0–2 N·m·s/rad, D_m 0–0.5 N·m·s/rad.
    """
    from ..components.arm import ArmParams

    def vec(lo, hi):
        return hnp.arrays(np.float64, (n_joints,), elements=_floats(lo, hi))

    return st.builds(
        ArmParams,
        stiffness=vec(100.0, 1000.0),
        rotor_inertia=vec(0.05, 0.5),
        joint_damping=vec(0.0, 2.0),
        motor_friction=vec(0.0, 0.5),
        head_frame=st.just(head_frame),
    )


def tank_params():
    """:class:`~phmassage.components.controller.TankParams`: T_min < T(0) < T_max, a narrow ramp."""
    from ..components.controller import TankParams

    def build(t_min, span, where, ramp):
        t_max = t_min + span
        return TankParams(
            initial_energy=t_min + where * span,
            min_energy=t_min,
            max_energy=t_max,
            transition=ramp * span,
        )

    return st.builds(build, _floats(0.01, 0.5), _floats(0.5, 10.0), _floats(0.0, 1.0), _floats(0.0, 0.2))
