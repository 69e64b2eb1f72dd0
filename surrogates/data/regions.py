"""The wake region: voxels near the hull and the wake axis, where planning-relevant errors live."""

from __future__ import annotations

import functools

import numpy as np

from .geometry import DOMAIN_M, Grid, HullGeometry


def wake_region_mask(
    resolution: int,
    angle: float,
    radius_m: float = 10.0,
    domain_m: float = DOMAIN_M,
    hull: HullGeometry = HullGeometry(),
) -> np.ndarray:
    """(R, R, R) bool: voxel centres within ``radius_m`` of the hull axis segment or of the wake
    axis, the ray from the stern along the inflow direction (cos theta, sin theta, 0).

    ``angle`` in degrees; negative for port-side (mirrored) cases.
    """
    g = Grid(int(resolution), (domain_m,) * 3)
    p = g.points().reshape(-1, 3)
    th = np.deg2rad(angle)
    d = np.array([np.cos(th), np.sin(th), 0.0])
    stern = np.array([hull.stern_x, 0.0, 0.0])
    rel = p - stern
    s = np.clip(rel @ d, 0.0, None)
    r_wake = np.linalg.norm(rel - s[:, None] * d, axis=1)
    xa = np.clip(p[:, 0], hull.bow_x, hull.stern_x)
    r_hull = np.sqrt((p[:, 0] - xa) ** 2 + p[:, 1] ** 2 + p[:, 2] ** 2)
    return (np.minimum(r_wake, r_hull) <= radius_m).reshape((resolution,) * 3)


@functools.lru_cache(maxsize=256)
def cached_wake_region_mask(
    resolution: int, angle: float, radius_m: float = 10.0, domain_m: float = DOMAIN_M
) -> np.ndarray:
    """:func:`wake_region_mask` for the default hull, computed once per (grid, angle, radius) in
    a process and returned read-only (0.46 s at 128^3, and every row of a condition needs it)."""
    m = wake_region_mask(int(resolution), float(angle), float(radius_m), float(domain_m))
    m.setflags(write=False)
    return m
