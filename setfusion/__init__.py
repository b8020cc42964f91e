"""setfusion: bounded-error (set-membership) fusion for robot localization.

Set types (:class:`Ellipsoid`, :class:`Strip`, :class:`Interval`, :class:`AngleInterval`),
fusion (closed form, the paper's Deller form, S-procedure SDP, exact 2-D) and their results are
exported here. The world model the C-estimator needs is the subpackage ``setfusion.world`` and
the C-estimator itself ``setfusion.estimator``; import them as such (``from setfusion.estimator
import CEstimator``). The theory is in ``docs/theory.md``.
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

# Ordered by topic: sets, fusion, results, errors. The world model and the C-estimator are
# subpackages, imported on their own: ``setfusion.world`` (maps, laser, ray casting, odometry)
# and ``setfusion.estimator`` (CEstimator, prediction, maintenance, EKF baseline).
__all__ = [
    # sets (relations (2)-(5))
    "AngleInterval",
    "Ellipsoid",
    "Interval",
    "Strip",
    "wrap_angle",
    # fusion (relations (6)-(7) and the appendix)
    "METHODS",
    "deller_update",
    "fuse",
    "fuse_orientation",
    "minkowski_sum",
    "minkowski_sum_many",
    "parallel_cut",
    "parallel_cut_batch",
    "sequential_cuts",
    "sequential_cuts_batch",
    # results
    "BatchCutResult",
    "Certificate",
    "FusionResult",
    "FusionStatus",
    "OrientationFusionResult",
    # errors
    "ConfigError",
    "InfeasibleError",
    "SetFusionError",
    "ShapeError",
    "SolverError",
    "ValidationError",
    "__version__",
]
