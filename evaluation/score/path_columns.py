"""A record's per-trajectory columns: planner paths and path-approximator trajectories scored on
the ground truth (``planning.path_metrics``)."""

from __future__ import annotations

import numpy as np
from planning import path_metrics, rasterize_waypoints, voxel_to_metres, waypoint_path_metrics

from evaluation.score.records import encode_paths


def score_paths(paths, truth, solid, voxel_m, speed, thresholds):
    return metrics_columns([path_metrics(p, truth, solid, voxel_m, speed, thresholds=thresholds) for p in paths])


def metrics_columns(ms) -> dict:
    """PathMetrics of K trajectories -> the record's per-trajectory columns."""
    return {
        "energy_j": [m.energy_j for m in ms],
        "length_m": [m.length_m for m in ms],
        "high_velocity_cells": [m.high_velocity_cells for m in ms],
        "turbulent_cells": [m.turbulent_cells for m in ms],
        "collision": [bool(m.collision) for m in ms],
    }


def trajectory_columns(src, ds, speed, angle, starts, truth, thresholds) -> dict:
    """A path approximator's trajectories, rasterised into 26-connected voxel paths and scored
    like the planners' paths; one that enters a hull voxel or leaves the domain collides."""
    ways, per = src.trajectories(
        speed,
        angle,
        voxel_to_metres(starts, ds.origin_m, ds.voxel_m),
        voxel_to_metres(ds.goal_index, ds.origin_m, ds.voxel_m),
    )
    ms = [
        waypoint_path_metrics(
            w, truth, ds.solid, ds.origin_m, ds.voxel_m, speed, s, ds.goal_index, thresholds=thresholds
        )
        for w, s in zip(ways, starts)
    ]
    cols = metrics_columns(ms)
    # kept as scored: nodes outside the domain clipped onto its faces (as path_metrics scores them)
    raster = [
        rasterize_waypoints(w, ds.origin_m, ds.voxel_m, ds.solid.shape, s, ds.goal_index) for w, s in zip(ways, starts)
    ]
    kept = [np.clip(r.path, 0, np.asarray(ds.solid.shape) - 1) for r in raster]
    return {
        "planned_cost_j": [float("nan")] * len(raster),
        "search_seconds": per * len(raster),
        "field_seconds": 0.0,
        "queue": "none",
        "seconds_per_trajectory": per,
        **cols,
        "paths": encode_paths(kept, ds.solid.shape),
    }
