"""Finite-volume cells onto the planning voxels: exact volume averages of the velocity vector.

The background mesh is a 32^3 lattice of the 155 m cube and every refinement halves a cell, so a
cell is either at most one voxel wide and lies inside one voxel (assigned by its centre; the
snapped cells at the hull are 0.15 m), or it is 2^k voxels wide and covers whole voxels: it is
split into voxel-sized sub-cubes whose velocity is the cell value plus the cell's limited gradient
times the sub-cube offset (a linear reconstruction that keeps the cell mean). Each voxel holds the
volume average of the vector over the water it contains (hull material left out, as for the
synthetic wakes) and its speed is the magnitude of that average.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..geometry import Grid


@dataclass(frozen=True)
class CellField:
    """One solved case's cells: ``centres`` (n, 3) m, ``volumes`` (n,) m^3, ``velocity`` (n, 3)
    m/s and ``gradient`` (n, 3, 3) 1/s with ``gradient[c, i, j]`` = dU_j/dx_i (OpenFOAM's order)."""

    centres: np.ndarray
    volumes: np.ndarray
    velocity: np.ndarray
    gradient: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.volumes)
        for name, arr, shape in (
            ("centres", self.centres, (n, 3)),
            ("velocity", self.velocity, (n, 3)),
            ("gradient", self.gradient, (n, 3, 3)),
        ):
            if arr.shape != shape:
                raise ValueError(f"CellField.{name}: expected shape {shape}, got {arr.shape}")
            if not np.isfinite(arr).all():
                raise ValueError(f"CellField.{name}: {int((~np.isfinite(arr)).sum())} non-finite values")
        if n == 0 or (self.volumes <= 0).any():
            raise ValueError("CellField.volumes: expected at least one cell, every volume > 0")


@dataclass(frozen=True)
class VoxelField:
    """A case averaged onto ``grid``: ``vector`` (3, R, R, R) m/s, ``speed`` (R, R, R) m/s,
    ``fluid_fraction`` (R, R, R) in 0..1, and ``filled`` voxels the mask calls water but no cell
    reached (the closed bay), given the mean of their neighbours."""

    vector: np.ndarray
    speed: np.ndarray
    fluid_fraction: np.ndarray
    filled: int


def _voxel_index(points: np.ndarray, grid: Grid) -> np.ndarray:
    """Flat voxel index (n,) of points (n, 3) m; -1 outside the grid."""
    R, h = grid.resolution, grid.voxel_m
    ijk = np.floor((points - np.asarray(grid.origin_m)) / h).astype(np.int64)
    inside = ((ijk >= 0) & (ijk < R)).all(axis=1)
    flat = (ijk[:, 0] * R + ijk[:, 1]) * R + ijk[:, 2]
    return np.where(inside, flat, -1)


def average_cells(cells: CellField, grid: Grid, solid: np.ndarray) -> VoxelField:
    """Volume averages of ``cells`` on ``grid``; ``solid`` (R, R, R) bool is the hull mask.

    Solid voxels hold zero. A water voxel with no cell volume in it (inside the closed bay, whose
    cavity the case does not resolve) takes the mean of its neighbours that have cells, repeated
    outwards until every water voxel has a value."""
    R, h = grid.resolution, grid.voxel_m
    n_vox = R**3
    vol_sum = np.zeros(n_vox)
    vec_sum = np.zeros((3, n_vox))
    edge = np.cbrt(cells.volumes)
    ratio = edge / h
    small = ratio < 1.5
    _accumulate(vol_sum, vec_sum, _voxel_index(cells.centres[small], grid), cells.volumes[small], cells.velocity[small])
    big = np.flatnonzero(~small)
    if big.size:
        m_all = np.rint(ratio[big]).astype(int)
        for m in np.unique(m_all):
            sel = big[m_all == m]
            frac = (np.arange(m) + 0.5) / m - 0.5  # sub-cube centre offsets, in cell edges
            off = np.stack(np.meshgrid(frac, frac, frac, indexing="ij"), axis=-1).reshape(-1, 3)
            e = edge[sel][:, None, None]
            delta = off[None, :, :] * e  # (c, m^3, 3) m
            pts = cells.centres[sel][:, None, :] + delta
            u = cells.velocity[sel][:, None, :] + np.einsum("csi,cij->csj", delta, cells.gradient[sel])
            v = np.repeat(cells.volumes[sel] / m**3, m**3)
            _accumulate(vol_sum, vec_sum, _voxel_index(pts.reshape(-1, 3), grid), v, u.reshape(-1, 3))
    has = vol_sum > 0
    vec = np.zeros((3, n_vox))
    vec[:, has] = vec_sum[:, has] / vol_sum[has]
    vec = vec.reshape(3, R, R, R)
    has = has.reshape(R, R, R)
    water = ~np.asarray(solid, bool)
    vec[:, ~water] = 0.0
    missing = water & ~has
    filled = int(missing.sum())
    known = water & has
    cube = np.ones((3, 3, 3))
    while missing.any():
        count = ndimage.convolve(known.astype(float), cube, mode="constant")
        reach = missing & (count > 0)
        if not reach.any():
            raise ValueError(f"{int(missing.sum())} water voxels are out of reach of every cell at {R}^3")
        for c in range(3):
            s = ndimage.convolve(np.where(known, vec[c], 0.0), cube, mode="constant")
            vec[c][reach] = s[reach] / count[reach]
        known |= reach
        missing &= ~reach
    frac = (vol_sum / h**3).reshape(R, R, R)
    return VoxelField(
        vector=vec.astype(np.float32),
        speed=np.linalg.norm(vec, axis=0).astype(np.float32),
        fluid_fraction=np.clip(frac, 0.0, 1.0).astype(np.float32),
        filled=filled,
    )


def _accumulate(vol_sum: np.ndarray, vec_sum: np.ndarray, idx: np.ndarray, vol: np.ndarray, u: np.ndarray) -> None:
    keep = idx >= 0
    idx, vol, u = idx[keep], vol[keep], u[keep]
    n = vol_sum.size
    vol_sum += np.bincount(idx, weights=vol, minlength=n)
    for c in range(3):
        vec_sum[c] += np.bincount(idx, weights=vol * u[:, c], minlength=n)
