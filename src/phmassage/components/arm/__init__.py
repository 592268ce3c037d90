"""Flexible-joint robot arm in port-Hamiltonian form (docs/physics.md §2, Spong's reduced model).

State ``x = (q, θ, p, p_θ) ∈ ℝ⁴ⁿ`` with ``p = M(q)q̇`` and ``p_θ = Bθ̇``; storage

    H = ½ pᵀM(q)⁻¹p + ½ p_θᵀB⁻¹p_θ + ½(θ − q)ᵀK(θ − q) + U_g(q),

explicit form ``ẋ = (J − R)∂H/∂x + G_m τ_m + G_e(q) W`` with ports ``motor`` (τ_m in, θ̇ out) and
``tool`` (the wrench W on the head, at the head-frame origin with world axes, in; the head twist
``V_head = J_R(q)q̇`` out).  Spong's assumption (docs/physics.md §2): each rotor is symmetric about its axis,
its mass is lumped into the preceding link and its kinetic energy comes only from its own spin.

The package, one idea per module:

* :mod:`~phmassage.components.arm.params`: :class:`ArmParams` (no Pinocchio needed);
* :mod:`~phmassage.components.arm.model`: loading the Pinocchio model (URDF, the bundled arm,
  example-robot-data) and checking it;
* :mod:`~phmassage.components.arm.element`: :class:`FlexibleJointArm`, the PH element;
* :mod:`~phmassage.components.arm.jacobians`: its closed-form local Jacobians.

The Pinocchio ``Model`` is a parameter (constant, shared); the ``pinocchio.Data`` is private scratch
workspace, one per arm object (not thread-safe: use one arm object per thread).
Pinocchio is imported in this package only (docs/developer.md, import order).
"""

from .element import FlexibleJointArm
from .params import BUNDLED_URDF, ArmParams

__all__ = ["ArmParams", "FlexibleJointArm", "BUNDLED_URDF"]
