"""Planner variants and the benchmark protocol's start sampling (docs/evaluation.md)."""

from __future__ import annotations

import numpy as np

N_STARTS = 36


def current_field(truth_velocity: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """The ``current`` planner's field: every traversable voxel set to the volume mean (m/s)
    of ``truth_velocity`` over traversable voxels; solid voxels keep 0. (R, R, R) float32."""
    v = np.asarray(truth_velocity, np.float32)
    s = np.asarray(solid, bool)
    out = np.zeros_like(v)
    out[~s] = np.float32(v[~s].astype(np.float64).mean())
    return out


def sample_starts(solid: np.ndarray, n: int = N_STARTS, seed: int = 0, face_index: int | None = None) -> np.ndarray:
    """``n`` distinct start voxels (n, 3) drawn uniformly, seeded, from the traversable voxels
    of the face x = R-1 (the wake outlet), or of x = ``face_index``.

    The draw depends only on the solid mask and the seed, so every planner variant of a
    condition gets the same starts.
    """
    s = np.asarray(solid, bool)
    i = s.shape[0] - 1 if face_index is None else int(face_index)
    jj, kk = np.nonzero(~s[i])
    if len(jj) < n:
        raise ValueError(f"starts: face x={i} has {len(jj)} traversable voxels, fewer than the {n} requested")
    pick = np.random.default_rng(seed).choice(len(jj), size=n, replace=False)
    pick.sort()
    return np.stack([np.full(n, i), jj[pick], kk[pick]], axis=1).astype(np.int64)


def condition_seed(speed: float, angle: float, base_seed: int = 0) -> int:
    """A seed per condition, stable across runs and planners (speed in cm/s, angle in 0.1 deg)."""
    return int(base_seed) * 1_000_003 + int(round(speed * 100)) * 1009 + int(round(angle * 10))


def condition_starts(solid: np.ndarray, speed: float, angle: float, n: int = N_STARTS, seed: int = 0) -> np.ndarray:
    """The benchmark's (n, 3) starts of condition (``speed`` m/s, ``angle`` deg): the same for
    every planner, every row and every run with the same ``seed`` (eval.seed)."""
    return sample_starts(solid, n, seed=condition_seed(speed, angle, seed))
