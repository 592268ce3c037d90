"""Parameters of a flexible-joint arm: elasticity, rotors, damping, the head (docs/physics.md §2, §9.1).

A frozen record, validated in ``__post_init__``, shareable between arms, networks and threads.
Nothing here needs Pinocchio.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..._validation import as_array, as_diagonal, require_nonnegative, require_positive
from ...errors import ParameterError

__all__ = ["ArmParams", "BUNDLED_URDF"]

#: Name of the bundled 4-DOF arm's URDF inside the package data (docs/physics.md §9.1).
BUNDLED_URDF = "arm4.urdf"


def _vector_field(name: str, value, size: int | None) -> np.ndarray:
    """A diagonal given as a vector (or a diagonal matrix; a scalar only if `size` is known)."""
    arr = as_array(name, value, "a vector of numbers (or a diagonal matrix)")  # no bools, no text
    if size is None:
        if arr.ndim == 0:
            raise ParameterError(
                f"`{name}` must be a vector (n,) of the joint values (or a diagonal (n, n) matrix); "
                f"got a scalar. Hint: FlexibleJointArm.from_example_robot_data accepts scalars."
            )
        size = arr.shape[0]
    out = as_diagonal(name, arr, size).copy()
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ArmParams:
    """Elasticity, rotor and damping parameters of a flexible-joint arm (docs/physics.md §2, §9.1).

    Diagonal matrices are given as vectors of length n (the number of joints); a diagonal (n, n)
    matrix is accepted too.  `motor_friction` may be a scalar (the same for every joint).

    Parameters
    ----------
    stiffness : array_like, shape (n,)
        K, joint stiffness, N·m/rad, > 0.
    rotor_inertia : array_like, shape (n,)
        B = diag(N²J_rotor), reflected rotor inertia (link side), kg·m², > 0.
    joint_damping : array_like, shape (n,)
        D_j, physical joint damping parallel to the spring, N·m·s/rad, ≥ 0.
    motor_friction : array_like or float, shape (n,)
        D_m, viscous motor friction, N·m·s/rad, ≥ 0 (default 0).
    head_frame : str
        Name of the Pinocchio frame of the massage head: the centre of its sphere.
    head_radius : float
        Radius of the spherical head, m, > 0.

    Examples
    --------
    >>> p = ArmParams.default()
    >>> p.n_joints, float(p.stiffness[0]), p.head_frame
    (4, 400.0, 'massage_head')
    """

    stiffness: np.ndarray  # K, N·m/rad, (n,)
    rotor_inertia: np.ndarray  # B, kg·m², (n,)
    joint_damping: np.ndarray  # D_j, N·m·s/rad, (n,)
    motor_friction: np.ndarray | float = 0.0  # D_m, N·m·s/rad, (n,) or scalar
    head_frame: str = "massage_head"  # frame at the centre of the spherical head
    head_radius: float = 0.02  # R, m

    def __post_init__(self):
        K = _vector_field("stiffness", self.stiffness, None)
        n = K.shape[0]
        if n == 0:
            raise ParameterError("`stiffness` must have at least one entry; got shape (0,).")
        require_positive("stiffness", K)
        B = _vector_field("rotor_inertia", self.rotor_inertia, n)
        require_positive("rotor_inertia", B)
        Dj = _vector_field("joint_damping", self.joint_damping, n)
        require_nonnegative("joint_damping", Dj)
        Dm = _vector_field("motor_friction", self.motor_friction, n)
        require_nonnegative("motor_friction", Dm)
        if not isinstance(self.head_frame, str) or not self.head_frame:
            raise ParameterError(f"`head_frame` must be a non-empty frame name; got {self.head_frame!r}.")
        r = require_positive("head_radius", self.head_radius, scalar=True)
        object.__setattr__(self, "stiffness", K)
        object.__setattr__(self, "rotor_inertia", B)
        object.__setattr__(self, "joint_damping", Dj)
        object.__setattr__(self, "motor_friction", Dm)
        object.__setattr__(self, "head_radius", float(r))

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.stiffness.shape[0])

    @classmethod
    def default(cls) -> ArmParams:
        """The defaults of the bundled 4-DOF arm (docs/physics.md §9.1)."""
        return cls(
            stiffness=np.array([400.0, 400.0, 200.0, 200.0]),
            rotor_inertia=np.array([0.30, 0.30, 0.10, 0.10]),
            joint_damping=np.array([1.0, 1.0, 0.5, 0.5]),
            motor_friction=0.0,
            head_frame="massage_head",
            head_radius=0.02,
        )

    def without_damping(self) -> ArmParams:
        """The same parameters with D_j = D_m = 0 (a conservative arm, for tests)."""
        return replace(self, joint_damping=np.zeros(self.n_joints), motor_friction=0.0)

    def __eq__(self, other):
        if not isinstance(other, ArmParams):
            return NotImplemented
        return (
            self.head_frame == other.head_frame
            and self.head_radius == other.head_radius
            and all(
                np.array_equal(getattr(self, f), getattr(other, f))
                for f in ("stiffness", "rotor_inertia", "joint_damping", "motor_friction")
            )
        )

    def __hash__(self):
        return hash(
            (
                self.head_frame,
                self.head_radius,
                *(tuple(getattr(self, f)) for f in ("stiffness", "rotor_inertia", "joint_damping")),
                tuple(self.motor_friction),
            )
        )
