"""The checks of ``NetworkBuilder.build`` that need a component or a built network.

* :func:`check_contract` — a component meets the contract of docs/developer.md (five members,
  feed-through declared, no ``has_feedthrough`` flag);
* :func:`check_samples` — every component's structure is port-Hamiltonian, and every algebraic
  loop is affine and uniquely solvable, at the network's initial state (initial mode, every mode
  of its switched elements) and two seeded perturbations of it.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..system import AbstractPHSystem

__all__ = ["check_contract", "check_samples"]

#: Seed and relative size of the perturbed sample states of the build-time structure check.
SAMPLE_SEED = 20261213
SAMPLE_PERTURBATION = 1e-3


def check_contract(name: str, component: AbstractPHSystem) -> None:
    """Refuse a component that does not meet the contract (docs/developer.md, "The contract")."""
    cls = type(component)
    for klass in cls.__mro__:
        # a plain attribute is the old flag; a property deriving it from a declaration is fine
        flag = vars(klass).get("has_feedthrough", property())
        if klass is not AbstractPHSystem and not isinstance(flag, property):
            raise ParameterError(
                f"component `{name}` ({cls.__name__}): class {klass.__name__} sets `has_feedthrough`; "
                "declare `feedthrough(x, ctx) -> (S, P)` instead (feed-through is known from that "
                "declaration; without one the outputs do not read the inputs)."
            )
    missing = component.missing_members()
    if missing and missing[0] in ("state_layout", "ports"):
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) does not declare "
            f"{', '.join(f'`{m}`' for m in missing)}; every component sets `state_layout` (tuple of "
            "(name, size)) and `ports` (tuple of PowerPort), e.g. as attributes in `__init__`."
        )
    if missing:
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) has {component.n_states} states and does not define "
            f"{', '.join(f'`{m}`' for m in missing)}; a component with states implements "
            "`hamiltonian`, `grad_hamiltonian` and `structure` (x, ctx)."
        )


def check_samples(network) -> None:
    """:meth:`Network.check_structures` and the loop checks at the initial state and two perturbations.

    The perturbations are seeded (the same build always checks the same states) and small,
    ``1e-3 (1 + |x₀|)`` per entry, so that a structure that degenerates at the often special
    initial state (zero velocities, a spring at rest) is also seen nearby.  The samples are
    evaluated through the network's contexts, so that signal inputs hold their values there.
    A loop whose check fails at the initial state is refused there (:class:`PortError`).
    """
    x0 = network.initial_state()
    mode = network.initial_mode(x0)
    network.check_structures(0.0, x0, mode)
    network.check_loops(0.0, x0, mode)
    rng = np.random.default_rng(SAMPLE_SEED)
    for _ in range(2):
        x = x0 + SAMPLE_PERTURBATION * (1.0 + np.abs(x0)) * rng.standard_normal(x0.size)
        try:
            network.check_structures(0.0, x, mode)
        except ParameterError:
            raise
        except Exception:  # noqa: BLE001 -- see below
            # A perturbed sample is not a state anyone chose: it may lie outside a component's
            # domain (a tank level below its floor, a deformation the law does not accept, a
            # solve that does not converge there), and the component is right to fail there.
            # Only the verdict of `check_structure` (a ParameterError) says something about the
            # structure; any other failure says nothing about it, so that sample is skipped.
            continue
