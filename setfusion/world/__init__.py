"""The simulated world: polygon maps, ray casting, the laser, collisions and odometry.

Plots live in :mod:`setfusion.world.plotting` (not imported here, so algorithms never pull in
matplotlib).
"""

from .collision import (
    CollisionResult,
    clearance,
    free_mask,
    in_collision,
    swept_disk_collision,
    swept_free_mask,
)
from .laser import LaserSensor, Scan, paper_sensor
from .loader import load_map
from .maps import SegmentSet, WorldMap, load_paper_map
from .odometry import (
    IncrementBounds,
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    OdometryIncrement,
    apply_motion,
    compose_pose,
    odometer_pose,
    relative_pose,
    sample_errors,
    synthetic_odometry,
    within_bounds,
)
from .raycast import cast_rays, cast_scan

__all__ = [
    "CollisionResult",
    "IncrementBounds",
    "LaserSensor",
    "MotionCommand",
    "MotionErrors",
    "OdometryErrorBounds",
    "OdometryIncrement",
    "Scan",
    "SegmentSet",
    "WorldMap",
    "apply_motion",
    "cast_rays",
    "cast_scan",
    "clearance",
    "compose_pose",
    "free_mask",
    "in_collision",
    "load_map",
    "load_paper_map",
    "odometer_pose",
    "paper_sensor",
    "relative_pose",
    "sample_errors",
    "swept_disk_collision",
    "swept_free_mask",
    "synthetic_odometry",
    "within_bounds",
]
