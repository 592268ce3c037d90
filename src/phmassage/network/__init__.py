"""Networks of PH components joined by power-conserving interconnections (docs/developer.md, "network").

A :class:`NetworkBuilder` collects named components (:class:`~phmassage.system.AbstractPHSystem`,
or built networks), interconnection elements (1- and 0-junctions, transformers, gyrators, any
Dirac structure), connects power ports and signal outputs to signal inputs, exports the remaining
power ports to sources, and :meth:`NetworkBuilder.build` returns a frozen :class:`Network`.

Joining two ports ``a`` and ``b`` (two components of complementary causality, or a component
and an element, or two elements) is the junction

    f_a = f_b,      e_a = −e_b                         (docs/conventions.md)

so that ``e_aᵀf_a + e_bᵀf_b = 0``.  All of it is one Dirac structure per mode
(:meth:`Network.interconnection_dirac`); the network resolves it once into the maps its
right-hand side uses (docs/tutorial-ports.md).

The package, by idea:

* :mod:`.builder` — :class:`NetworkBuilder`: declaration and the checks of :meth:`~NetworkBuilder.build`;
* :mod:`.elements` — the interconnection elements (junctions, transformer, gyrator, Dirac structures);
* :mod:`.causality` — the composed interconnection and its causal plan per mode (causal conflicts);
* :mod:`.general` — the inputs of a network by its causal plans (elements, resistive loops);
* :mod:`.declaration` — what a network is declared of (a network used as a component is flattened);
* :mod:`.checks` — the component contract and the structure and loop checks at sample states;
* :mod:`.blame` — which user callback (source, switching function, component member) raised;
* :mod:`.network` — :class:`Network` (right-hand side, ledger powers, named evaluation, switching);
* :mod:`.evaluation` — :class:`NetworkEvaluation`, the checked evaluation of a state by name;
* :mod:`.plan` — the per-mode evaluation plans: the hot paths as generated functions;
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
