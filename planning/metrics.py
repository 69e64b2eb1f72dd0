"""Path metrics on the ground-truth field (SPEC section 7)."""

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
    turbulent_cells: steps with |v(n_i) - v(n_{i-1})| >= epsilon."""

    energy_j: float
    length_m: float
    high_velocity_cells: int
    turbulent_cells: int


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
    v = np.asarray(truth_velocity, np.float64)[p[:, 0], p[:, 1], p[:, 2]]
    steps = np.sqrt((np.diff(p, axis=0) ** 2).sum(1)) * float(voxel_m)
    energy = float((drag.force(v[1:]) * steps).sum())
    return PathMetrics(
        energy_j=energy,
        length_m=float(steps.sum()),
        high_velocity_cells=int((v >= thresholds.high_velocity).sum()),
        turbulent_cells=int((np.abs(np.diff(v)) >= thresholds.turbulence).sum()),
    )
