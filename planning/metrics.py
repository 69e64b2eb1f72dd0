"""Path metrics on the ground-truth field (docs/evaluation.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .drag import DragModel

TURBULENCE_FRACTION = 0.005  # epsilon = 0.5 % of the freestream speed


@dataclass(frozen=True)
class FieldThresholds:
    """Per-field thresholds, computed once and shared by every path scored on that field.

    high_velocity: median(v) + std(v) over traversable voxels (m/s); turbulence: epsilon (m/s).
    """

    high_velocity: float
    turbulence: float

    @classmethod
    def of(cls, truth_velocity: np.ndarray, solid: np.ndarray, freestream_speed: float) -> "FieldThresholds":
        v = np.asarray(truth_velocity, np.float64)[~np.asarray(solid, bool)]
        return cls(float(np.median(v) + v.std()), TURBULENCE_FRACTION * float(freestream_speed))


@dataclass(frozen=True)
class PathMetrics:
    """energy_j: J; length_m: m; high_velocity_cells: path nodes with v >= threshold;
    turbulent_cells: steps with |v(n_i) - v(n_{i-1})| >= epsilon; collision: the path enters a
    hull voxel, leaves the domain or takes a step that is not 26-connected (never averaged as a
    valid path)."""

    energy_j: float
    length_m: float
    high_velocity_cells: int
    turbulent_cells: int
    collision: bool = False


def energy_cost(path: np.ndarray, velocity: np.ndarray, voxel_m: float, drag: DragModel = DragModel()) -> float:
    """Energy (J) of ``path`` (L, 3) voxel indices on ``velocity`` (R, R, R) m/s: the sum over
    steps of F_D(n_{i+1}) x step length (m), the planner's own edge cost."""
    p = np.asarray(path, np.int64)
    if len(p) < 2:
        return 0.0
    steps = np.sqrt((np.diff(p, axis=0) ** 2).sum(1)) * float(voxel_m)
    f = drag.force(np.asarray(velocity)[p[1:, 0], p[1:, 1], p[1:, 2]])
    return float((f * steps).sum())


def path_metrics(
    path: np.ndarray,
    truth_velocity: np.ndarray,
    solid: np.ndarray,
    voxel_m: float,
    freestream_speed: float,
    drag: DragModel = DragModel(),
    thresholds: FieldThresholds | None = None,
) -> PathMetrics:
    """Score one path (L, 3) voxel indices on the ground-truth ``truth_velocity`` (R, R, R) m/s.

    Pass ``thresholds`` (from :meth:`FieldThresholds.of`) when scoring many paths of one field.
    """
    p = np.asarray(path, np.int64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ValueError(f"path: expected shape (L, 3) voxel indices, got {p.shape}")
    if thresholds is None:
        thresholds = FieldThresholds.of(truth_velocity, solid, freestream_speed)
    shape = np.asarray(np.shape(truth_velocity))
    inside = bool(((p >= 0) & (p < shape)).all())
    jumps = bool(len(p) > 1 and (np.abs(np.diff(p, axis=0)).max() > 1))
    q = np.clip(p, 0, shape - 1)
    # gather, then widen: converting the whole field first cost 16 MB per path at 128^3
    v = np.asarray(np.asarray(truth_velocity)[q[:, 0], q[:, 1], q[:, 2]], np.float64)
    steps = np.sqrt((np.diff(q, axis=0) ** 2).sum(1)) * float(voxel_m)
    return PathMetrics(
        energy_j=energy_cost(q, truth_velocity, voxel_m, drag),
        length_m=float(steps.sum()),
        high_velocity_cells=int((v >= thresholds.high_velocity).sum()),
        turbulent_cells=int((np.abs(np.diff(v)) >= thresholds.turbulence).sum()),
        collision=bool(not inside or jumps or np.asarray(solid, bool)[q[:, 0], q[:, 1], q[:, 2]].any()),
    )
