"""phmassage.dirac: Dirac structures (docs/physics.md §1, §7; docs/developer.md).

* :mod:`.kernel` — :class:`KernelDirac` (checks, power residual, image basis), :func:`join`, :func:`compose`.
* :mod:`.explicit` — :func:`reduce_to_explicit` to ``ExplicitPH(J, R, g, S, P)``,
  :func:`close_resistive_ports`, :func:`explicit_to_kernel`.
* :mod:`.elements` — :func:`junction_dirac`, :func:`transformer_dirac`, :func:`gyrator_dirac`.
* :mod:`.switched` — :class:`SwitchedDirac`, :func:`contact_dirac`, :func:`paper_contact_dirac`,
  :class:`ContactJunction`.
"""

from .elements import gyrator_dirac, junction_dirac, transformer_dirac
from .explicit import ExplicitPH, KernelForm, close_resistive_ports, explicit_to_kernel, reduce_to_explicit
from .kernel import KernelDirac, compose, default_tolerance, join
from .switched import (
    CONTACT_PORTS,
    ContactJunction,
    SwitchedDirac,
    contact_dirac,
    contact_matrices,
    paper_contact_dirac,
)

__all__ = [
    "KernelDirac",
    "compose",
    "join",
    "default_tolerance",
    "ExplicitPH",
    "KernelForm",
    "reduce_to_explicit",
    "close_resistive_ports",
    "explicit_to_kernel",
    "SwitchedDirac",
    "contact_dirac",
    "contact_matrices",
    "paper_contact_dirac",
    "ContactJunction",
    "CONTACT_PORTS",
    "junction_dirac",
    "transformer_dirac",
    "gyrator_dirac",
]
