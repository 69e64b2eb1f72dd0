"""Exact energy-weighted 3D path planning through a host vehicle's wake (numpy + numba, no torch)."""

from .drag import DragModel
from .metrics import FieldThresholds, PathMetrics, energy_cost, path_metrics
from .errors import PlanningError
from .search import PlanResult, path_cost, plan, tie_break_spread
from .waypoints import rasterize_waypoints, waypoint_path_metrics
from .grid import metres_to_voxel, voxel_to_metres
from .variants import N_STARTS, condition_seed, condition_starts, current_field, sample_starts

__all__ = [
    "DragModel",
    "FieldThresholds",
    "PathMetrics",
    "PlanResult",
    "PlanningError",
    "N_STARTS",
    "condition_seed",
    "condition_starts",
    "metres_to_voxel",
    "voxel_to_metres",
    "current_field",
    "energy_cost",
    "path_cost",
    "rasterize_waypoints",
    "tie_break_spread",
    "waypoint_path_metrics",
    "path_metrics",
    "plan",
    "sample_starts",
]
