"""Voxel indices and metres on the planning grid: voxel (i, j, k) covers
[origin + i h, origin + (i + 1) h) on each axis; its centre is origin + (i + 0.5) h."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def voxel_to_metres(idx: np.ndarray, origin_m: Sequence[float], voxel_m: float) -> np.ndarray:
    """(..., 3) voxel indices -> (..., 3) voxel-centre coordinates (m), float64."""
    return np.asarray(origin_m, float) + (np.asarray(idx, float) + 0.5) * float(voxel_m)


def metres_to_voxel(points_m: np.ndarray, origin_m: Sequence[float], voxel_m: float) -> np.ndarray:
    """(..., 3) coordinates (m) -> (..., 3) indices of the voxels containing them, int64
    (the inverse of :func:`voxel_to_metres` on voxel centres; not clipped to the grid)."""
    return np.floor((np.asarray(points_m, np.float64) - np.asarray(origin_m, np.float64)) / float(voxel_m)).astype(
        np.int64
    )
