"""phmassage.lie: SO(3), SE(3) and the contact splitting se(3) = R_xy ⊕ (se(2) × ℝ_z).

Twists linear first, V = (v, ω); wrenches W = (f, τ) (docs/conventions.md, docs/physics.md §1).
"""

# each module's public names, listed once in its own ``__all__``
from .se3 import *  # noqa: F403
from .se3 import __all__ as _se3_names
from .so3 import *  # noqa: F403
from .so3 import __all__ as _so3_names
from .split import *  # noqa: F403
from .split import __all__ as _split_names

__all__ = [*_so3_names, *_se3_names, *_split_names]
