"""Small typed aliases used across the toolkit (in the spirit of spatialmath)."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
"""Any float64 array."""
IntArray: TypeAlias = npt.NDArray[np.int64]
"""Any int64 array."""
BoolArray: TypeAlias = npt.NDArray[np.bool_]
"""Any boolean array."""
Vector: TypeAlias = FloatArray
"""A vector of shape (n,)."""
Vector2: TypeAlias = FloatArray
"""A planar vector of shape (2,)."""
Matrix: TypeAlias = FloatArray
"""A matrix of shape (n, n)."""
Pose: TypeAlias = FloatArray
"""A planar configuration (x, y, theta) of shape (3,); inches and radians."""
ArrayLike: TypeAlias = npt.ArrayLike
