"""Fusion of ellipsoids with strips: closed form, the paper's Deller form, SDP and exact.

The cvxpy-based members (:func:`sdp_fusion`, :func:`exact_fusion`, :func:`mvee`, …) are loaded
lazily, on first access, so ``import setfusion`` does not pay cvxpy's ~1 s import time.
"""

from __future__ import annotations

import importlib
from typing import Any

from .api import METHODS, fuse
from .closed_form import (
    STATUS_EMPTY,
    STATUS_REDUCED,
    STATUS_TANGENT,
    STATUS_UNCHANGED,
    BatchCutResult,
    parallel_cut,
    parallel_cut_batch,
    sequential_cuts,
    sequential_cuts_batch,
    status_from_code,
)
from .deller import deller_update
from .merge import (
    MergedStripArrays,
    MergedStrips,
    merge_parallel_strips,
    merge_parallel_strips_batch,
)
from .minkowski import minkowski_parameter, minkowski_sum, minkowski_sum_many, minkowski_weights
from .orientation import OrientationFusionResult, fuse_orientation
from .result import Certificate, FusionResult, FusionStatus

_LAZY = {
    "sdp_fusion": ".sdp",
    "SdpFusion": ".sdp",
    "exact_fusion": ".exact",
    "mvee": ".mvee",
    "khachiyan_mvee": ".mvee",
    "MveeResult": ".mvee",
    "ReferenceProblem": ".reference",
    "reference_problems": ".reference",
    "random_cases": ".reference",
}


def __getattr__(name: str) -> Any:
    """Load the cvxpy-based members on first access."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "METHODS",
    "STATUS_EMPTY",
    "STATUS_REDUCED",
    "STATUS_TANGENT",
    "STATUS_UNCHANGED",
    "BatchCutResult",
    "Certificate",
    "FusionResult",
    "FusionStatus",
    "MergedStripArrays",
    "MergedStrips",
    "MveeResult",
    "OrientationFusionResult",
    "ReferenceProblem",
    "SdpFusion",
    "deller_update",
    "exact_fusion",
    "fuse",
    "fuse_orientation",
    "khachiyan_mvee",
    "merge_parallel_strips",
    "merge_parallel_strips_batch",
    "minkowski_parameter",
    "minkowski_sum",
    "minkowski_sum_many",
    "minkowski_weights",
    "mvee",
    "parallel_cut",
    "parallel_cut_batch",
    "random_cases",
    "reference_problems",
    "sdp_fusion",
    "sequential_cuts",
    "sequential_cuts_batch",
    "status_from_code",
]
