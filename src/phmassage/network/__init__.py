"""Networks of PH components joined by power-conserving junctions (docs/developer.md, "network").

A :class:`NetworkBuilder` collects named components (:class:`~phmassage.system.AbstractPHSystem`),
connects power ports of complementary causality and signal outputs to signal inputs, exports the
remaining power ports to sources, and :meth:`NetworkBuilder.build` returns a frozen
:class:`Network`.

Connecting a ``flow_out`` port ``a`` to an ``effort_out`` port ``b`` is the junction

    f_a = f_b,      e_a = −e_b                         (PHYSICS.md §1, docs/conventions.md)

so that ``e_aᵀf_a + e_bᵀf_b = 0``.  The junction is a constant Dirac structure
(:meth:`Network.interconnection_dirac`).

The package, by idea:

* :mod:`.builder` — :class:`NetworkBuilder`: declaration and the checks of :meth:`~NetworkBuilder.build`
  (wiring, algebraic loops, the component contract and its structure at sample states);
* :mod:`.network` — :class:`Network` (right-hand side, ledger powers, named evaluation, switching)
  and :class:`NetworkEvaluation`;
* :mod:`.wiring` — the index arrays ``U = sign · Y[src]`` and the per-component slots;
* :mod:`.workspace` — the evaluation cache of the last point (the library's one cache);
* :mod:`.jacobian` — the network Jacobian by the chain rule over the local Jacobians;
* :mod:`.describe` — the wiring as text and as a Dirac structure;
* :mod:`.constraint` — :class:`ConstrainedNetwork`: an exported constraint port (zero flow, free
  effort), its multiplier eliminated at every evaluation (the ideal rolling head).
"""

from .builder import NetworkBuilder
from .constraint import ConstrainedNetwork, ConstraintInput
from .network import Network, NetworkEvaluation

__all__ = ["NetworkBuilder", "Network", "NetworkEvaluation", "ConstrainedNetwork", "ConstraintInput"]
