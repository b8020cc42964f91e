"""setfusion: bounded-error (set-membership) fusion for robot localization.

Set types (:class:`Ellipsoid`, :class:`Strip`, :class:`Interval`, :class:`AngleInterval`),
fusion (closed form, the paper's Deller form, S-procedure SDP, exact 2-D), the world model the
C-estimator needs (``setfusion.world``) and the C-estimator itself (``setfusion.estimator``).
"""

from . import _numba  # noqa: F401 - first: numba's cache directory, before numba is imported
from .errors import (
    ConfigError,
    InfeasibleError,
    SetFusionError,
    ShapeError,
    SolverError,
    ValidationError,
)
from .fusion import (
    METHODS,
    BatchCutResult,
    Certificate,
    FusionResult,
    FusionStatus,
    OrientationFusionResult,
    deller_update,
    fuse,
    fuse_orientation,
    minkowski_sum,
    minkowski_sum_many,
    parallel_cut,
    parallel_cut_batch,
    sequential_cuts,
    sequential_cuts_batch,
)
from .sets import AngleInterval, Ellipsoid, Interval, Strip, wrap_angle

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "AngleInterval",
    "BatchCutResult",
    "OrientationFusionResult",
    "deller_update",
    "fuse",
    "fuse_orientation",
    "minkowski_sum",
    "minkowski_sum_many",
    "parallel_cut_batch",
    "sequential_cuts",
    "sequential_cuts_batch",
    "Certificate",
    "ConfigError",
    "Ellipsoid",
    "FusionResult",
    "FusionStatus",
    "InfeasibleError",
    "Interval",
    "SetFusionError",
    "ShapeError",
    "SolverError",
    "Strip",
    "ValidationError",
    "parallel_cut",
    "wrap_angle",
    "__version__",
]
