"""The Sensory Uncertainty Field planner (Takeda & Latombe [7], as the paper uses it).

* :mod:`planning.field` — the field over (x, y, θ) (the C-estimator's own prediction on a grid):
  :class:`GridSpec`, :class:`SufField`, :func:`compute_suf_field`, its cache key;
* :mod:`planning.suf` — the planner on the field: :class:`PlannerConfig`, :func:`plan_path`,
  :func:`plan_paper_paths`;
* :mod:`planning.graph` — the free grid graph and its shortest paths (length + λ ∫ f ds);
* :mod:`planning.certified` — the certified planner: every leg certified under the predicted
  sets (:func:`plan_certified`);
* :mod:`planning.refine` — CasADi/IPOPT refinement, checked against the graph path;
* :mod:`planning.waypoints` — where to localize: the rule Δε > W of the paper's section 3;
* :mod:`planning.cache` — the on-disk ``.npz`` cache of fields;
* :mod:`planning.plotting` — heat maps and paths (the only module that imports matplotlib).
"""

from .cache import FieldCache, cache_key, default_cache_dir
from .certified import CertifiedPath, CertifiedPlannerConfig, plan_certified, predicted_sets
from .errors import PlanningError
from .field import FieldMeasure, GridSpec, SufField, compute_suf_field, default_prior
from .graph import (
    GraphPath,
    GridField2D,
    GridGraph,
    WorldCollisionChecker,
    build_grid_graph,
    path_objective,
    sensing_headings,
    shortest_path,
)
from .refine import RefineConfig, RefinementResult, refine_path
from .suf import (
    PaperPaths,
    PlannedPath,
    PlannerConfig,
    default_odometry_bounds,
    plan_paper_paths,
    plan_path,
)
from .waypoints import (
    WaypointConfig,
    WaypointPlan,
    WaypointReason,
    drift_growth,
    place_waypoints,
)

__all__ = [
    "CertifiedPath",
    "CertifiedPlannerConfig",
    "FieldCache",
    "FieldMeasure",
    "GraphPath",
    "GridField2D",
    "GridGraph",
    "GridSpec",
    "PaperPaths",
    "PlannedPath",
    "PlannerConfig",
    "PlanningError",
    "RefineConfig",
    "RefinementResult",
    "SufField",
    "WaypointConfig",
    "WaypointPlan",
    "WaypointReason",
    "WorldCollisionChecker",
    "build_grid_graph",
    "cache_key",
    "compute_suf_field",
    "default_cache_dir",
    "default_odometry_bounds",
    "default_prior",
    "drift_growth",
    "path_objective",
    "plan_certified",
    "predicted_sets",
    "place_waypoints",
    "sensing_headings",
    "plan_paper_paths",
    "plan_path",
    "refine_path",
    "shortest_path",
]
