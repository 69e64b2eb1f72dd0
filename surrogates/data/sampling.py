"""The analytic wake model (``synthetic.py``) sampled on an R^3 grid: cell averages, the hull's
solid voxels zeroed, per-angle work reused across speeds."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from .geometry import Grid, HullGeometry, goal_voxel, voxelise_hull
from .synthetic import (
    REFINE_TOLERANCE,
    SyntheticField,
    WakeParameters,
    check_condition,
    flow_components,
    reynolds_factor,
)


class _AngleCache:
    """Per-angle flow components on one grid: the normalised field depends on U only via Re.

    With ``params.cell_sample_m > 0`` each voxel holds the average of the velocity vector over
    ``n^3`` sub-points (``n = ceil(voxel / cell_sample_m)``), as a finite-volume solution is a
    cell average, so fine features (the propeller race, the hull's shoulders) reach coarse grids
    in proportion to the volume they fill instead of vanishing between voxel centres.
    Sub-points inside hull material are left out of the average; in the bay cavity the vector is
    scaled by ``bay_cavity_speed``.
    """

    def __init__(self, grid: Grid, hull: HullGeometry, params: WakeParameters):
        self.grid, self.hull, self.params = grid, hull, params
        self.points = grid.points().reshape(-1, 3)
        self.solid = voxelise_hull(grid, hull)
        self.goal = goal_voxel(grid, self.solid, hull)
        self.in_bay = hull.inside_bay(self.points).reshape((grid.resolution,) * 3) & ~self.solid
        self._angle = None

    def samples_per_axis(self) -> int:
        h = self.params.cell_sample_m
        return 1 if h <= 0 else max(1, int(np.ceil(self.grid.voxel_m / h - 1e-9)))

    def _components(self, angle: float):
        base, deficit = flow_components(self.points, angle, self.hull, self.params)
        n = self.samples_per_axis()
        f = self.params.bay_cavity_speed
        if n == 1:
            bay = self.in_bay.reshape(-1)
            base[bay] *= f
            deficit[bay] *= f
            return base, deficit
        # Average where the flow differs from the free stream (or might, next to the hull); in
        # the far field a voxel's average equals its centre value to within REFINE_TOLERANCE.
        from scipy.ndimage import binary_dilation

        g, R = self.grid, self.grid.resolution
        d = np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle)), 0.0])
        busy = (np.abs(base - d).max(1) + np.abs(deficit) > REFINE_TOLERANCE).reshape(R, R, R)
        cube = np.ones((3, 3, 3), bool)
        busy = binary_dilation(busy, cube) | binary_dilation(self.solid | self.in_bay, cube, iterations=2)
        todo = np.flatnonzero(busy)
        offs = (np.arange(n) + 0.5) / n - 0.5
        sub = np.stack(np.meshgrid(offs, offs, offs, indexing="ij"), -1).reshape(-1, 3) * g.voxel_m
        step = max(1, 2_000_000 // n**3)
        for c0 in range(0, len(todo), step):
            idx = todo[c0 : c0 + step]
            pts = (self.points[idx][:, None, :] + sub[None]).reshape(-1, 3)
            b, dfc = flow_components(pts, angle, self.hull, self.params)
            fluid = ~self.hull.inside_hull(pts)
            scale = np.where(self.hull.inside_bay(pts), f, 1.0) * fluid
            w = fluid.reshape(-1, n**3).sum(1).astype(float)
            w[w == 0] = 1.0
            base[idx] = (b * scale[:, None]).reshape(-1, n**3, 3).sum(1) / w[:, None]
            deficit[idx] = (dfc * scale).reshape(-1, n**3).sum(1) / w
        return base, deficit

    def field(self, speed: float, angle: float) -> np.ndarray:
        if self._angle != angle:
            self._base, self._deficit = self._components(angle)
            self._angle = angle
        d = np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle)), 0.0])
        u = self._base - (reynolds_factor(speed, self.hull, self.params) * self._deficit)[:, None] * d
        R = self.grid.resolution
        v = (speed * np.sqrt(np.einsum("ij,ij->i", u, u))).reshape(R, R, R).astype(np.float32)
        v[self.solid] = 0.0
        return v


def synthesize(
    speed: float,
    angle: float,
    resolution: int = 64,
    *,
    hull: HullGeometry = HullGeometry(),
    params: WakeParameters = WakeParameters(),
) -> SyntheticField:
    """Synthetic wake for one condition: ``speed`` m/s, ``angle`` deg, on an R^3 grid.

    >>> f = synthesize(2.0, 20.0, resolution=32)
    >>> f.velocity.shape, f.velocity.dtype
    ((32, 32, 32), dtype('float32'))
    """
    check_condition(speed, angle)
    grid = Grid(int(resolution))
    cache = _AngleCache(grid, hull, params)
    return _make_field(cache, float(speed), float(angle))


def _make_field(cache: _AngleCache, speed: float, angle: float) -> SyntheticField:
    g = cache.grid
    return SyntheticField(
        speed=speed,
        angle=angle,
        velocity=cache.field(speed, angle),
        solid=cache.solid,
        goal_index=cache.goal,
        voxel_m=g.voxel_m,
        domain_m=tuple(g.domain_m),
        origin_m=tuple(g.origin_m),
        parameters=asdict(cache.params),
    )


def synthesize_many(speeds, angles, resolution: int = 64, *, hull=HullGeometry(), params=WakeParameters()):
    """Yield a :class:`SyntheticField` per (speed, angle) pair, reusing per-angle work.

    Pairs are visited grouped by angle, in the order given within each angle group.
    """
    speeds = np.asarray(speeds, float)
    angles = np.asarray(angles, float)
    for s, a in zip(speeds, angles):
        check_condition(s, a)
    cache = _AngleCache(Grid(int(resolution)), hull, params)
    for idx in np.argsort(angles, kind="stable"):
        yield int(idx), _make_field(cache, float(speeds[idx]), float(angles[idx]))
