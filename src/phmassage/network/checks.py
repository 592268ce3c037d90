"""The checks of ``NetworkBuilder.build`` that need a component or a built network.

* :func:`check_contract` — a component meets the contract of docs/developer.md (five members,
  a well-formed ``state_layout``, ``ports`` and signals with names used once, feed-through
  declared, no ``has_feedthrough`` flag);
* :func:`check_samples` — every component's structure is port-Hamiltonian, and every algebraic
  loop is affine and uniquely solvable, at the network's initial state (initial mode, every mode
  of its switched elements) and two seeded perturbations of it.  A user callback (a component's
  member, an element's switching function) that raises at the initial state is reported as a
  :class:`~phmassage.errors.ParameterError` naming it (:mod:`.blame`), its exception chained.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError, PHMassageError, PortError
from ..ports import PowerPort, SignalPort
from ..system import AbstractPHSystem, StateLayout
from .blame import find_culprit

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
    undeclared = [m for m in ("state_layout", "ports") if not hasattr(component, m)]
    if undeclared:
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) does not declare "
            f"{', '.join(f'`{m}`' for m in undeclared)}; every component sets `state_layout` (tuple of "
            "(name, size)) and `ports` (tuple of PowerPort), e.g. as attributes in `__init__`."
        )
    try:
        StateLayout(component.state_layout)
    except ParameterError as exc:
        raise ParameterError(f"component `{name}` ({cls.__name__}): {exc}") from None
    _check_ports(name, component)
    missing = component.missing_members()
    if missing:
        raise ParameterError(
            f"component `{name}` ({cls.__name__}) has {component.n_states} states and does not define "
            f"{', '.join(f'`{m}`' for m in missing)}; a component with states implements "
            "`hamiltonian`, `grad_hamiltonian` and `structure` (x, ctx)."
        )


def _check_ports(name: str, component: AbstractPHSystem) -> None:
    """`ports` a tuple of PowerPort and the signals tuples of SignalPort, every name used once.

    A name given twice would make the second port unreachable by ``connect`` (the builder finds the
    first) while it still takes its place in ``u``: its input would never be written.
    """
    label = f"component `{name}` ({type(component).__name__})"
    seen: dict[str, str] = {}
    for member, cls in (("ports", PowerPort), ("signal_outputs", SignalPort), ("signal_inputs", SignalPort)):
        value = getattr(component, member)
        if not isinstance(value, tuple | list) or not all(isinstance(p, cls) for p in value):
            raise PortError(
                f"{label}: `{member}` must be a tuple of {cls.__name__}; got {value!r} "
                f"({type(value).__name__})."
            )
        for p in value:
            if p.name in seen:
                raise PortError(
                    f"{label} declares the port `{p.name}` twice (in `{seen[p.name]}`"
                    f"{'' if seen[p.name] == member else f' and `{member}`'}); port and signal names "
                    "are unique within a component."
                )
            seen[p.name] = member


def check_samples(network) -> None:
    """:meth:`Network.check_structures` and the loop checks at the initial state and two perturbations.

    The perturbations are seeded (the same build always checks the same states) and small,
    ``1e-3 (1 + |x₀|)`` per entry, so that a structure that degenerates at the often special
    initial state (zero velocities, a spring at rest) is also seen nearby; a component whose
    values are not finite at a perturbed sample is skipped there (outside its domain, below).
    The samples are evaluated through the network's contexts, so that signal inputs hold their
    values there.
    A loop whose check fails at the initial state is refused there (:class:`PortError`).
    A user callback that raises at the initial state is a :class:`ParameterError` naming it
    (the component and its member, or the element whose switching function it is), with the
    exception as ``__cause__``; the library's own errors pass as they are.
    """
    x0 = _at_initial_state(network, "the initial state", network.initial_state)
    mode = _at_initial_state(network, "the initial mode", network.initial_mode, x0)
    _at_initial_state(network, "the structure check", network.check_structures, 0.0, x0, mode)
    _at_initial_state(network, "the loop check", network.check_loops, 0.0, x0, mode)
    rng = np.random.default_rng(SAMPLE_SEED)
    for _ in range(2):
        x = x0 + SAMPLE_PERTURBATION * (1.0 + np.abs(x0)) * rng.standard_normal(x0.size)
        try:
            network.check_structures(0.0, x, mode, skip_nonfinite=True)
        except ParameterError:
            raise
        except Exception:  # noqa: BLE001 -- see below
            # A perturbed sample is not a state anyone chose: it may lie outside a component's
            # domain (a tank level below its floor, a deformation the law does not accept, a
            # solve that does not converge there), and the component is right to fail there.
            # Only the verdict of `check_structure` (a ParameterError) says something about the
            # structure; any other failure says nothing about it, so that sample is skipped.
            continue


def _at_initial_state(network, step: str, call, *args):
    """``call(*args)``, one of the build's steps at the initial state (`step`, e.g. "the initial
    mode"); the exception of a user callback becomes a ParameterError naming the callback."""
    try:
        return call(*args)
    except PHMassageError:
        raise
    except Exception as err:
        culprit = find_culprit(network, err)
        if culprit is None:  # raised by the library's own code: a bug, reported as it is
            raise
        raise ParameterError(
            f"{culprit.what} raised {type(err).__name__} ({err}) at the network's initial state "
            f"(t = 0, each component's `default_state()`), computing {step} in `build()`; it must "
            "be defined there."
        ) from err
