"""The C-estimator (the paper's sections 3-4): consensus, maintenance, matching, lines, fusion.

* :mod:`~setfusion.estimator.state` — the consensus X̂ / X̃ (location ellipse × orientation arc);
* :mod:`~setfusion.estimator.maintenance` — odometric maintenance (sound motion sets);
* :mod:`~setfusion.estimator.matching` — hypotheses, predicted scans, the mapping 𝓕, the gate;
* :mod:`~setfusion.estimator.lines` — TLS lines with guaranteed parameter bounds;
* :mod:`~setfusion.estimator.constraints` — strips and orientation intervals from lines;
* :mod:`~setfusion.estimator.config` — the estimator's configuration;
* :mod:`~setfusion.estimator.cestimator` — the estimation cycle and its result;
* :mod:`~setfusion.estimator.prediction` — the shared prediction path (used by the SUF planner);
* :mod:`~setfusion.estimator.ekf` — the EKF baseline on the same lines;
* :mod:`~setfusion.estimator.cycle_plots` — plots of a cycle's stages (matplotlib; imported
  on demand).
"""

from .cestimator import (
    CEstimator,
    EstimationResult,
    EstimationStatus,
    SolverFallback,
    StageTimings,
)
from .config import CEstimatorConfig
from .constraints import LineConstraint, RejectedConstraint, RejectionReason
from .ekf import EkfConfig, EkfLocalizer, EkfUpdateResult
from .lines import LineBoundConfig, LineFit, LineStatus, fit_line, line_covariance
from .maintenance import maintain, maintain_many
from .matching import MatchingConfig, MatchResult, PointCode
from .prediction import (
    PredictedConstraints,
    PredictedUncertainty,
    PriorModel,
    predict_constraints,
    predict_uncertainty,
    predict_uncertainty_grid,
)
from .state import Consensus

__all__ = [
    "CEstimator",
    "CEstimatorConfig",
    "Consensus",
    "EkfConfig",
    "EkfLocalizer",
    "EkfUpdateResult",
    "EstimationResult",
    "EstimationStatus",
    "LineBoundConfig",
    "LineConstraint",
    "LineFit",
    "LineStatus",
    "MatchResult",
    "MatchingConfig",
    "PointCode",
    "PredictedConstraints",
    "PredictedUncertainty",
    "PriorModel",
    "RejectedConstraint",
    "RejectionReason",
    "SolverFallback",
    "StageTimings",
    "fit_line",
    "line_covariance",
    "maintain",
    "maintain_many",
    "predict_constraints",
    "predict_uncertainty",
    "predict_uncertainty_grid",
]
