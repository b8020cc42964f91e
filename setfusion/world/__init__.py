"""The simulated world: polygon maps, ray casting, the laser, collisions and odometry."""

from .maps import SegmentSet, WorldMap, load_map, load_paper_map
from .raycast import cast_rays, cast_scan

__all__ = ["SegmentSet", "WorldMap", "cast_rays", "cast_scan", "load_map", "load_paper_map"]
