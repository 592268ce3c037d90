"""Law kernels: one implementation, run as Python or compiled with numba (docs/developer.md).

A *law kernel* is a plain function of floats and float arrays (a constitutive law, a frame, a
residual) written in the subset of Python that numba compiles: loops, arithmetic, ``math`` and
the NumPy array functions numba supports, no objects.  It is written once and called from
everywhere:

* :func:`jitable` marks a kernel that other kernels call.  Called from Python it *is* the plain
  function (the reference path); called from a compiled kernel it is compiled with it.
* :func:`entry` makes a kernel that Python calls on the hot path a :class:`Kernel`: ``k.py`` is
  the plain function, ``k.jit`` the same function compiled by ``numba.njit(cache=True)`` on first
  use, and ``k.get(kind)`` picks one by the kernel kind of a network.

The kernel kind is chosen per network at build (``NetworkBuilder.build(kernels=...)``):

* ``"numba"``: compiled kernels (an error naming `kernels` if numba cannot be imported);
* ``"python"``: the plain functions, identical results to round-off (the fallback);
* ``"auto"`` (default): the kind the environment variable ``PHMASSAGE_KERNELS`` names
  (``numba`` or ``python``), else ``"python"``.  Measured (docs/developer.md, "What the
  compiled kernels gain"): compiled kernels make a simulation's steady state ~1.3x faster but a
  process pays ~0.5 s to load them (10-30 s to compile them the first time), so for the default
  10-s run and for a 48-point sweep the plain kernels finish first; ask for ``"numba"`` for long
  runs and long-lived processes (notebooks, many runs in one process).

numba is imported only when a kernel is first compiled, never at ``import phmassage`` nor at
build.
Compiled kernels are cached on disk (numba's ``cache=True``, beside the module); numba checks the
entry module's time stamp only, so an entry point and the jitable kernels it calls live in one
module or the cache is cleared after editing them (``NUMBA_CACHE_DIR``, docs/developer.md).
"""

from __future__ import annotations

import importlib.util
import os
import pathlib
from collections.abc import Callable
from typing import final

from .errors import ParameterError

__all__ = [
    "KINDS",
    "Kernel",
    "entry",
    "jitable",
    "numba_available",
    "picklable_state",
    "resolve_kind",
    "restore_state",
]

#: The kernel kinds a network can be built with.
KINDS = ("auto", "numba", "python")

_JITABLE: list[Callable] = []  # kernels called by kernels, registered with numba on first compile
_REGISTERED = 0  # how many of _JITABLE numba knows
_NUMBA: list = []  # [module] once imported, [None] when it cannot be


def _numba():
    """The numba module, or None where it cannot be imported (tried once)."""
    if not _NUMBA:
        try:
            import numba
        except Exception:  # ImportError, or a broken install (llvmlite mismatch)
            numba = None
        _NUMBA.append(numba)
    return _NUMBA[0]


def numba_available() -> bool:
    """True where numba is installed (found without importing it; an install that then fails to
    import is reported when a kernel is first compiled)."""
    if _NUMBA:
        return _NUMBA[0] is not None
    return importlib.util.find_spec("numba") is not None


def cache_present() -> bool:
    """True if numba's on-disk cache holds compiled kernels of this package (index files ``*.nbi``
    under ``NUMBA_CACHE_DIR`` when set, else in the package's ``__pycache__`` folders).

    A cheap look, no import of numba: False means the next compiled run compiles (seconds to
    tens of seconds, once); the command line says so before it starts.
    """
    base = os.environ.get("NUMBA_CACHE_DIR")
    root = pathlib.Path(base) if base else pathlib.Path(__file__).resolve().parent
    try:
        return next(root.rglob("*.nbi"), None) is not None
    except OSError:
        return False


def resolve_kind(kernels: str) -> str:
    """``"numba"`` or ``"python"`` for the `kernels` option (module docstring).

    >>> resolve_kind("python")
    'python'
    """
    if kernels not in KINDS:
        raise ParameterError(f"`kernels` must be one of {', '.join(map(repr, KINDS))}; got {kernels!r}.")
    if kernels == "auto":
        env = os.environ.get("PHMASSAGE_KERNELS", "").strip().lower()
        if env not in ("", "auto", "numba", "python"):
            raise ParameterError(
                f"environment variable `PHMASSAGE_KERNELS` must be 'numba' or 'python'; got {env!r}."
            )
        kernels = "numba" if env == "numba" else "python"
    if kernels == "numba" and not numba_available():
        raise ParameterError(
            "`kernels='numba'`: numba cannot be imported here. Hint: `pip install numba`, or build "
            "with kernels='python' (same results, slower)."
        )
    return kernels


def jitable(fn: Callable) -> Callable:
    """Mark `fn` as a kernel that compiled kernels may call; returns `fn` itself."""
    _JITABLE.append(fn)
    return fn


def _register_jitables(numba) -> None:
    global _REGISTERED
    from numba.extending import register_jitable

    while _REGISTERED < len(_JITABLE):
        register_jitable(_JITABLE[_REGISTERED])
        _REGISTERED += 1


@final
class Kernel:
    """A hot-path kernel: the plain function and, on first use, its compiled twin.

    Parameters
    ----------
    fn : callable
        The kernel, numba-compilable Python.

    Attributes
    ----------
    py : callable
        The plain function (the reference path; what ``kernels="python"`` runs).
    """

    def __init__(self, fn: Callable):
        self.py = fn
        self._jit = None
        self.__name__ = fn.__name__
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn

    def __call__(self, *args):
        return self.py(*args)

    def __repr__(self) -> str:
        return f"Kernel({self.py.__module__}.{self.__name__})"

    @property
    def jit(self) -> Callable:
        """The compiled kernel (numba ``njit(cache=True)``), compiled on first use."""
        if self._jit is None:
            numba = _numba()
            if numba is None:
                raise ParameterError(
                    f"kernel `{self.__name__}`: numba cannot be imported. Hint: `pip install numba`, "
                    "or use kernels='python'."
                )
            _register_jitables(numba)
            self._jit = numba.njit(cache=True)(self.py)
        return self._jit

    def bind(self, owner, name: str, kind: str) -> None:
        """Set the attribute `name` of `owner` to the function of `kind` (a component's
        ``bind_kernels``).

        For ``"numba"`` it is first a stand-in that compiles the kernel (importing numba) on its
        first call and then puts the compiled kernel in its own place: binding at build imports
        nothing.
        """
        if kind != "numba":
            setattr(owner, name, self.get(kind))  # the plain function; an unknown kind raises
            owner.__dict__.setdefault("_kernel_kinds", {})[name] = kind
            return
        owner.__dict__.setdefault("_kernel_kinds", {})[name] = kind

        def first_call(*args):
            fn = self.jit
            setattr(owner, name, fn)
            return fn(*args)

        setattr(owner, name, self._jit if self._jit is not None else first_call)

    def get(self, kind: str) -> Callable:
        """The function for the kernel kind `kind` (``"numba"`` or ``"python"``)."""
        if kind == "python":
            return self.py
        if kind == "numba":
            return self.jit
        raise ParameterError(f"`kind` must be 'numba' or 'python'; got {kind!r}.")


def picklable_state(owner) -> dict:
    """``owner.__dict__`` without the callables :meth:`Kernel.bind` set: a component's
    ``__getstate__`` (plain functions of a Kernel and compiled kernels do not pickle by name)."""
    state = owner.__dict__.copy()
    for name in state.get("_kernel_kinds", {}):
        state.pop(name, None)
    return state


def restore_state(owner, state: dict) -> None:
    """A component's ``__setstate__``: the state of :func:`picklable_state`, then
    ``owner.bind_kernels(kind)`` for the kind it was bound to."""
    owner.__dict__.update(state)
    for kind in dict.fromkeys(state.get("_kernel_kinds", {}).values()):
        owner.bind_kernels(kind)


def entry(fn: Callable) -> Kernel:
    """``Kernel(fn)``: a kernel called from Python on the hot path (module docstring)."""
    return Kernel(fn)
