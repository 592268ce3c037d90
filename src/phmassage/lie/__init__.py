"""phmassage.lie: SO(3), SE(3) and the contact splitting se(3) = R_xy ⊕ (se(2) × ℝ_z).

Twists linear first, V = (v, ω); wrenches W = (f, τ) (docs/conventions.md, docs/physics.md §1).
"""

from .se3 import ad, adjoint, coad, coadjoint, exp6, hat6, inverse, log6, vee6
from .so3 import exp3, hat3, left_jacobian3, log3, right_jacobian3, right_jacobian3_inverse, vee3
from .split import (
    CONTACT_PROJECTION,
    ROLLING_PROJECTION,
    contact_frame,
    lift,
    se2r_adjoint,
    se2r_body_velocity,
    se2r_coordinates,
    se2r_hat,
    se2r_left_fields,
    se2r_left_rate,
    se2r_matrix,
    se2r_right_fields,
    se2r_right_rate,
    split,
)

__all__ = [
    "hat3",
    "vee3",
    "exp3",
    "log3",
    "left_jacobian3",
    "right_jacobian3",
    "right_jacobian3_inverse",
    "hat6",
    "vee6",
    "exp6",
    "log6",
    "inverse",
    "adjoint",
    "coadjoint",
    "ad",
    "coad",
    "CONTACT_PROJECTION",
    "ROLLING_PROJECTION",
    "split",
    "lift",
    "contact_frame",
    "se2r_matrix",
    "se2r_coordinates",
    "se2r_hat",
    "se2r_adjoint",
    "se2r_right_rate",
    "se2r_left_rate",
    "se2r_body_velocity",
    "se2r_left_fields",
    "se2r_right_fields",
]
