"""Waypoint trajectories (path approximators) on the planners' footing (docs/evaluation.md).

A trajectory of continuous waypoints in metres is rasterised into a 26-connected voxel path: a
3D line walk between the voxels of consecutive waypoints (each step moves to one of the 26
neighbours), from the start voxel to the goal voxel. It is then scored by the same
:func:`planning.path_metrics` as every planner, so energy is the planner's own edge cost and a
path through the hull or out of the domain is a collision, never a cheap shortcut.

>>> import numpy as np
>>> line_walk(np.array([0, 0, 0]), np.array([3, 1, 0])).tolist()
[[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .grid import metres_to_voxel

import numpy as np

from .drag import DragModel
from .metrics import FieldThresholds, PathMetrics, path_metrics


def line_walk(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """26-connected voxels (n + 1, 3) from voxel ``a`` to voxel ``b`` inclusive, n = max |b - a|:
    the integer points nearest the segment at n equal steps (3D Bresenham in effect)."""
    a = np.asarray(a, np.int64)
    d = np.asarray(b, np.int64) - a
    n = int(np.abs(d).max())
    if n == 0:
        return a[None].copy()
    t = np.arange(n + 1)[:, None] / n
    return a + np.floor(t * d + 0.5).astype(np.int64)


@dataclass(frozen=True)
class RasterizedPath:
    """path: (L, 3) int64 voxel indices, start first, goal last (may lie outside the grid where
    the trajectory leaves the domain); left_domain: a waypoint lies outside the grid."""

    path: np.ndarray
    left_domain: bool


def rasterize_waypoints(waypoints_m: np.ndarray, origin_m: Sequence[float], voxel_m: float, shape: Sequence[int], start: Sequence[int] | None = None, goal: Sequence[int] | None = None) -> RasterizedPath:
    """(n, 3) waypoints in metres -> a 26-connected voxel path through every waypoint's voxel.

    ``start`` and ``goal`` voxels, when given, are joined to the first and last waypoint, so the
    path is always a complete start-to-goal path (a trajectory that stops short pays for the
    rest of the way). Consecutive duplicates are dropped.
    """
    w = np.asarray(waypoints_m, np.float64)
    if w.ndim != 2 or w.shape[1] != 3 or len(w) == 0:
        raise ValueError(f"waypoints_m: expected shape (n, 3) metres, got {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError("waypoints_m: expected finite coordinates, found NaN/inf")
    idx = metres_to_voxel(w, origin_m, voxel_m)
    shp = np.asarray(shape, np.int64)
    left = bool(((idx < 0) | (idx >= shp)).any())
    pts = [np.asarray(start, np.int64)[None]] if start is not None else []
    pts.append(idx)
    if goal is not None:
        pts.append(np.asarray(goal, np.int64)[None])
    v = np.concatenate(pts)
    walk = [v[:1]] + [line_walk(v[i], v[i + 1])[1:] for i in range(len(v) - 1)]
    p = np.concatenate(walk)
    keep = np.ones(len(p), bool)
    keep[1:] = (np.diff(p, axis=0) != 0).any(1)
    return RasterizedPath(p[keep], left)


def waypoint_path_metrics(
    waypoints_m: np.ndarray,
    truth_velocity: np.ndarray,
    solid: np.ndarray,
    origin_m: Sequence[float],
    voxel_m: float,
    freestream_speed: float,
    start: Sequence[int],
    goal: Sequence[int],
    drag: DragModel = DragModel(),
    thresholds: FieldThresholds | None = None,
) -> PathMetrics:
    """Rasterise a waypoint trajectory and score it like any planner's path on the ground truth;
    ``collision`` is set when it enters a hull voxel or leaves the domain."""
    r = rasterize_waypoints(waypoints_m, origin_m, voxel_m, np.shape(truth_velocity), start, goal)
    m = path_metrics(r.path, truth_velocity, solid, voxel_m, freestream_speed, drag, thresholds)
    if r.left_domain and not m.collision:
        m = PathMetrics(m.energy_j, m.length_m, m.high_velocity_cells, m.turbulent_cells, True)
    return m
