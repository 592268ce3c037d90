"""Interconnection elements: junctions, transformers, gyrators and any Dirac structure.

An element is a stateless, power-conserving multiport of the interconnection, not a component:
it stores and dissipates nothing and has no causality of its own (the network works out which of
its port variables are determined by which, :mod:`.causality`).  Each port ``"<name>.<port>"``
carries a pair ``(f, e)`` whose pairing ``eᵀf`` is the power *into the element*, and joining a
component port (or another element's port) to it is the ordinary pairwise junction of
docs/conventions.md, ``f_a = f_b``, ``e_a = −e_b``.  Each element is a
:class:`~phmassage.dirac.kernel.KernelDirac` on its ports (one per mode for a switched one),
built and checked at construction: the 1- and 0-junctions, the transformer and the gyrator of
:mod:`phmassage.dirac.elements`, and any user structure with its own port names
(:class:`DiracElement`), or a :class:`~phmassage.dirac.switched.SwitchedDirac` with its switching
function; the mode of a switched element is carried by a stateless, portless component
(:class:`ModeCarrier`) so that the network's events and modes treat it like any switched
component.

Power: each structure satisfies ``Σ_ports eᵀf = 0`` (checked by ``tests/unit/test_network_elements.py``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import final

import numpy as np

from ..dirac.elements import as_ratio, gyrator_dirac, junction_dirac, transformer_dirac
from ..dirac.kernel import KernelDirac
from ..dirac.switched import SwitchedDirac
from ..errors import DiracError, ParameterError
from ..ports import SignalPort
from ..system import AbstractPHSystem

__all__ = [
    "AbstractElement",
    "Junction",
    "Transformer",
    "Gyrator",
    "DiracElement",
    "ModeCarrier",
    "check_element_dirac",
]


# ---------------------------------------------------------------------------------------------- elements
class AbstractElement(ABC):
    """A stateless power-conserving multiport of a network's interconnection (module docstring).

    Attributes
    ----------
    kind : str
        What it is, for ``describe`` ("1-junction", "transformer", …).
    ports : mapping str → int
        Its port names (without the element's name) and dims, in order.
    modes : tuple of str
        Mode names of a switched element; empty otherwise.
    """

    kind: str = "element"
    modes: tuple[str, ...] = ()

    @property
    @abstractmethod
    def ports(self) -> Mapping[str, int]:
        """Port name → dim."""

    @abstractmethod
    def dirac(self, mode: int = 0) -> KernelDirac:
        """Its Dirac structure (in mode `mode` for a switched element)."""

    def describe(self) -> str:
        """One line: kind and ports."""
        return f"{self.kind} ({', '.join(f'{p} dim {d}' for p, d in self.ports.items())})"


class _Fixed(AbstractElement):
    """An element with one structure, built at construction."""

    _structure: KernelDirac

    @property
    def ports(self):
        return dict(self._structure.ports)

    def dirac(self, mode: int = 0) -> KernelDirac:
        return self._structure


@final
class Junction(_Fixed):
    """A 1-junction (common flow) or a 0-junction (common effort), :func:`junction_dirac`.

    Examples
    --------
    >>> Junction("effort", 3, signs=(1, -1, 1)).describe()
    '0-junction, signs (+1, -1, +1) (0 dim 1, 1 dim 1, 2 dim 1)'
    """

    def __init__(self, common: str, n_ports: int, dim: int = 1, signs=None):
        self._structure = junction_dirac(common, n_ports, dim, signs)
        self.common = common
        n = int(n_ports)
        self.signs = (1,) * n if signs is None else tuple(int(v) for v in np.asarray(signs, float).ravel())
        self.kind = ("1-junction" if common == "flow" else "0-junction") + (
            f", signs ({', '.join(f'{s:+d}' for s in self.signs)})" if signs is not None else ""
        )


@final
class Transformer(_Fixed):
    """``f₁ = N f₀``, ``e₀ = −Nᵀ e₁`` (:func:`transformer_dirac`): a lever, a gear, a kinematic map."""

    kind = "transformer"

    def __init__(self, ratio):
        self._structure = transformer_dirac(ratio)
        self.ratio = as_ratio("ratio", ratio)


@final
class Gyrator(_Fixed):
    """``e₁ = G f₀``, ``e₀ = −Gᵀ f₁`` (:func:`gyrator_dirac`): an electromechanical converter."""

    kind = "gyrator"

    def __init__(self, modulus):
        self._structure = gyrator_dirac(modulus)
        self.modulus = as_ratio("modulus", modulus)


def _default_mode_for(value: float) -> int:
    """Two modes: 0 where the switching function is positive, 1 elsewhere (the contact rule)."""
    return 0 if value > 0 else 1


@final
class DiracElement(AbstractElement):
    """Any Dirac structure as an element: a :class:`KernelDirac`, or a :class:`SwitchedDirac`.

    Parameters
    ----------
    dirac : KernelDirac or SwitchedDirac
        The structure; its port names become the element's ports.
    switching_function : callable, optional
        Required for a SwitchedDirac: ``switching_function(t, signals) -> float`` (``signals`` the
        element's signal inputs by name), whose sign changes switch the mode.
    mode_for : callable, optional
        ``mode_for(value) -> mode index``; default for two modes: 0 where the value is positive,
        1 elsewhere.  Required for more modes.
    signal_inputs : sequence of SignalPort or (name, size)
        Signals the switching function reads, wired with ``connect("pub.signal", "name.signal")``.
    """

    kind = "Dirac structure"

    def __init__(self, dirac, *, switching_function=None, mode_for=None, signal_inputs=()):
        if isinstance(dirac, SwitchedDirac):
            self._structures = tuple(dirac[i] for i in range(len(dirac)))
            self.modes = tuple(dirac.modes)
            if switching_function is None or not callable(switching_function):
                raise ParameterError(
                    "a SwitchedDirac needs `switching_function(t, signals) -> float` (its sign "
                    f"selects the mode among {self.modes})."
                )
            if mode_for is None:
                if len(self.modes) != 2:
                    raise ParameterError(
                        f"`mode_for(value) -> mode index` is required for {len(self.modes)} modes."
                    )
                mode_for = _default_mode_for
            elif not callable(mode_for):
                raise ParameterError(f"`mode_for` must be callable; got {mode_for!r}.")
            self.kind = "switched Dirac structure, modes " + "/".join(self.modes)
        elif isinstance(dirac, KernelDirac):
            self._structures = (dirac,)
            if switching_function is not None or mode_for is not None or signal_inputs:
                raise ParameterError(
                    "`switching_function`, `mode_for` and `signal_inputs` are for a SwitchedDirac only."
                )
        else:
            raise ParameterError(
                f"`dirac` must be a KernelDirac or a SwitchedDirac; got {type(dirac).__name__}."
            )
        self.switching_function = switching_function
        self.mode_for = mode_for
        self.signal_inputs = tuple(
            s if isinstance(s, SignalPort) else SignalPort(str(s[0]), int(s[1])) for s in signal_inputs
        )

    @property
    def ports(self):
        return dict(self._structures[0].ports)

    def dirac(self, mode: int = 0) -> KernelDirac:
        return self._structures[int(mode)]


def check_element_dirac(name: str, element: AbstractElement) -> None:
    """Re-check each mode's structure of `element`, raising DiracError naming the element."""
    for m in range(max(1, len(element.modes))):
        try:
            element.dirac(m).check()
        except DiracError as exc:
            where = f" in mode `{element.modes[m]}`" if element.modes else ""
            raise DiracError(f"element `{name}` ({element.kind}){where}: {exc}") from None


# ---------------------------------------------------------------------------------------------- modes
@final
class ModeCarrier(AbstractPHSystem):
    """The component that carries a switched element's mode (no states, no power ports).

    A switched element (:class:`DiracElement` of a SwitchedDirac) appears among the network's
    components under its own name so that the network's modes, switching functions and events
    treat it as any switched component; it stores, dissipates and exchanges nothing (its ledger
    lines are zero).

    Parameters
    ----------
    element : DiracElement
        The switched element.
    """

    state_layout = ()
    ports = ()

    def __init__(self, element: DiracElement):
        self.element = element
        self.modes = element.modes
        self.signal_inputs = element.signal_inputs
        self._switching: Callable = element.switching_function
        self._mode_for: Callable = element.mode_for

    def switching_function(self, x, ctx) -> float:
        return float(self._switching(ctx.t, ctx.signals))

    def mode_for(self, value: float) -> int:
        return int(self._mode_for(value))

    def __repr__(self) -> str:
        return f"ModeCarrier({self.element.kind})"
