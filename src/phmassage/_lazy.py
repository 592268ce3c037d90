"""Names of a package imported on first use (PEP 562 module ``__getattr__``).

``import phmassage`` and ``import phmassage.tasks.names`` stay quick: the names that need numpy,
scipy or Pinocchio are looked up in their submodule only when first asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping

__all__ = ["lazy_getattr"]


def lazy_getattr(package: str, table: Mapping[str, str], namespace: dict) -> Callable[[str], object]:
    """A module ``__getattr__`` for `package`: name → ``getattr(package.<table[name]>, name)``.

    The value is stored in `namespace` (the package's ``globals()``), so each name is looked up
    once; a name not in `table` raises :class:`AttributeError` as for any module.
    """

    def __getattr__(name: str):
        if name in table:
            value = getattr(importlib.import_module(f".{table[name]}", package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
