"""Array aliases used in signatures (documentation only; shapes are checked at runtime)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Vec3 = FloatArray  # shape (3,)
Vec6 = FloatArray  # shape (6,), twist (v, ω) or wrench (f, τ)
Mat3 = FloatArray  # shape (3, 3)
Mat6 = FloatArray  # shape (6, 6)
Pose = FloatArray  # shape (4, 4), homogeneous transform T_ab
