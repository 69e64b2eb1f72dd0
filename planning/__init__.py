"""Exact energy-weighted 3D path planning through a host vehicle's wake (numpy + numba, no torch)."""

from .drag import DragModel
from .metrics import FieldThresholds, PathMetrics, energy_cost, path_metrics
from .search import PlanningError, PlanResult, path_cost, plan, tie_break_spread
from .waypoints import rasterize_waypoints, waypoint_path_metrics
from .variants import N_STARTS, condition_seed, current_field, sample_starts

__all__ = [
    "DragModel",
    "FieldThresholds",
    "PathMetrics",
    "PlanResult",
    "PlanningError",
    "N_STARTS",
    "condition_seed",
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
