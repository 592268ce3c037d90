"""phmassage.dirac: Dirac structures (docs/physics.md §1, §7; docs/developer.md).

* :mod:`.kernel` — :class:`KernelDirac` (checks, power residual, image basis), :func:`join`, :func:`compose`.
* :mod:`.explicit` — :func:`reduce_to_explicit` to ``ExplicitPH(J, R, g, S, P)``,
  :func:`close_resistive_ports`, :func:`explicit_to_kernel`.
* :mod:`.elements` — :func:`junction_dirac`, :func:`transformer_dirac`, :func:`gyrator_dirac`.
* :mod:`.switched` — :class:`SwitchedDirac`, :func:`contact_dirac`, :func:`paper_contact_dirac`,
  :class:`ContactJunction`.
"""

from . import elements, explicit, kernel, switched
from .elements import *  # noqa: F403
from .explicit import *  # noqa: F403
from .kernel import *  # noqa: F403
from .switched import *  # noqa: F403

#: each public name is listed once, in its module
__all__ = [*kernel.__all__, *explicit.__all__, *switched.__all__, *elements.__all__]
