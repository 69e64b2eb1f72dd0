"""Exact energy-weighted 3D path planning through a host vehicle's wake (numpy + numba, no torch)."""

from .drag import DragModel
from .metrics import FieldThresholds, PathMetrics, path_metrics
from .search import PlanningError, PlanResult, path_cost, plan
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
    "path_cost",
    "path_metrics",
    "plan",
    "sample_starts",
]
