"""Waypoint trajectories (path approximators) on the planners' footing (docs/evaluation.md).

A trajectory of continuous waypoints in metres is rasterised into a 26-connected voxel path: a
3D line walk between the voxels of consecutive waypoints (each step moves to one of the 26
neighbours), from the start voxel to the goal voxel. Waypoints are spaced finer than a voxel, so
that walk is a staircase: a diagonal trajectory visits an axis neighbour on the way to each
diagonal one (1 + 1 = 2 voxel lengths for a sqrt(2) step: up to +41 % in a plane, +73 % along a
space diagonal), and a trajectory wavering on a voxel face steps back and forth across it. Both
are the raster's, not the trajectory's: :func:`cut_corners` keeps a subsequence of the walk's
voxels in which each is the 26-neighbour of the one before, so the path takes the diagonal steps a
planner would. It is then scored by the same :func:`planning.path_metrics` as every planner, so
energy is the planner's own edge cost; a trajectory whose walk enters a hull voxel or leaves the
domain is a collision (the uncut walk decides, so no corner cut can hide one), never a cheap
shortcut.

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


def cut_corners(walk: np.ndarray) -> np.ndarray:
    """The 26-connected walk (L, 3) without its staircase corners and back-steps: a subsequence,
    first and last voxel kept, in which consecutive voxels are 26-neighbours. A voxel is dropped
    when the voxel after it is already a neighbour of the one before it (a corner), and a return
    to the voxel before drops both steps (a back-step).

    >>> cut_corners(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0]])).tolist()
    [[0, 0, 0], [1, 1, 0], [2, 2, 0]]
    >>> cut_corners(np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0]])).tolist()
    [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
    """
    w = np.asarray(walk, np.int64)
    out: list[np.ndarray] = [w[0]]
    for q in w[1:]:
        if len(out) >= 2 and np.abs(q - out[-2]).max() <= 1:
            if (q == out[-2]).all():
                out.pop()  # back-step: the voxel left and returned to
            else:
                out[-1] = q  # corner: go straight to q
        elif not (q == out[-1]).all():
            out.append(q)
    return np.stack(out)


@dataclass(frozen=True)
class RasterizedPath:
    """path: (L, 3) int64 voxel indices, start first, goal last, corners cut (may lie outside the
    grid where the trajectory leaves the domain); walk: (M, 3) the uncut line walk through every
    waypoint's voxel, M >= L, of which ``path`` is a subsequence; left_domain: a waypoint lies
    outside the grid."""

    path: np.ndarray
    left_domain: bool
    walk: np.ndarray


def rasterize_waypoints(
    waypoints_m: np.ndarray,
    origin_m: Sequence[float],
    voxel_m: float,
    shape: Sequence[int],
    start: Sequence[int] | None = None,
    goal: Sequence[int] | None = None,
) -> RasterizedPath:
    """(n, 3) waypoints in metres -> a 26-connected voxel path along the trajectory: the line walk
    through every waypoint's voxel, its corners and back-steps cut (:func:`cut_corners`).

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
    return RasterizedPath(cut_corners(p[keep]), left, p[keep])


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
    ``collision`` is set when its uncut walk enters a hull voxel or leaves the domain."""
    r = rasterize_waypoints(waypoints_m, origin_m, voxel_m, np.shape(truth_velocity), start, goal)
    m = path_metrics(r.path, truth_velocity, solid, voxel_m, freestream_speed, drag, thresholds)
    shp = np.asarray(np.shape(solid))
    inside = ((r.walk >= 0) & (r.walk < shp)).all(1)
    walk_hits = bool(np.asarray(solid, bool)[tuple(r.walk[inside].T)].any())
    if (r.left_domain or walk_hits) and not m.collision:
        m = PathMetrics(m.energy_j, m.length_m, m.high_velocity_cells, m.turbulent_cells, True)
    return m
