"""XLUUV host geometry and the planning grid (docs/synthetic_wakes.md, frame and geometry).

Frame: metres, origin at the hull's geometric centre, x along the hull axis from bow (-11 m) to
stern (+11 m), y to starboard, z up. The grid is a cube of ``domain`` metres centred on the hull
with R voxels per axis; voxel (i, j, k) has its centre at ``origin + (i + 0.5) * voxel``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DOMAIN_M = 155.0


@dataclass(frozen=True)
class HullGeometry:
    """The generalised XLUUV reference hull of the paper's Table 1 (all lengths in metres)."""

    length: float = 22.0
    beam: float = 2.2
    depth: float = 2.7
    nose_length: float = 3.0  # ellipsoidal nose
    tail_length: float = 5.0  # taper from full section to the propeller hub
    tail_radius: float = 0.65  # hub/disk radius at the stern, disk diameter 1.25 m
    section_exponent: float = 4.0  # superellipse: flattened sides with curved edges
    bay_width: float = 1.40
    bay_depth: float = 2.20
    bay_length: float = 6.00
    bay_centre_from_bow: float = 7.0
    disk_diameter: float = 1.25

    @property
    def bow_x(self) -> float:
        return -0.5 * self.length

    @property
    def stern_x(self) -> float:
        return 0.5 * self.length

    @property
    def equivalent_radius(self) -> float:
        """Radius of the circle with the hull's mid-section area (m)."""
        return float(np.sqrt(0.25 * self.beam * self.depth))

    def section_scale(self, x: np.ndarray) -> np.ndarray:
        """Fraction (0..1) of the full cross-section at axial position ``x`` (m)."""
        x = np.asarray(x, dtype=np.float64)
        s = np.zeros_like(x)
        inside = (x >= self.bow_x) & (x <= self.stern_x)
        xn = self.bow_x + self.nose_length
        xt = self.stern_x - self.tail_length
        nose = inside & (x < xn)
        s[nose] = np.sqrt(np.clip(1.0 - ((xn - x[nose]) / self.nose_length) ** 2, 0.0, 1.0))
        mid = inside & (x >= xn) & (x <= xt)
        s[mid] = 1.0
        tail = inside & (x > xt)
        end = self.tail_radius / (0.5 * min(self.beam, self.depth))
        t = (x[tail] - xt) / self.tail_length
        s[tail] = end + (1.0 - end) * 0.5 * (1.0 + np.cos(np.pi * t))
        return s

    def inside_hull(self, p: np.ndarray) -> np.ndarray:
        """True where points ``p`` (..., 3) metres lie inside the hull material (bay excluded)."""
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        s = self.section_scale(x)
        n = self.section_exponent
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.abs(y / (0.5 * self.beam * s)) ** n + np.abs(z / (0.5 * self.depth * s)) ** n
        body = (s > 0) & (q <= 1.0)
        return body & ~self.inside_bay(p)

    def inside_bay(self, p: np.ndarray) -> np.ndarray:
        """True inside the payload-bay cavity, open from below."""
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        xc = self.bow_x + self.bay_centre_from_bow
        bottom = -0.5 * self.depth
        return (
            (np.abs(x - xc) <= 0.5 * self.bay_length)
            & (np.abs(y) <= 0.5 * self.bay_width)
            & (z >= bottom - 1e-9)
            & (z <= bottom + self.bay_depth)
        )

    @property
    def bay_opening_centre(self) -> np.ndarray:
        """Geometric centre of the bay opening in the hull's bottom face (m)."""
        return np.array([self.bow_x + self.bay_centre_from_bow, 0.0, -0.5 * self.depth])


@dataclass(frozen=True)
class Grid:
    """A cubic voxel grid of ``resolution`` per axis over ``domain_m`` metres, hull centred."""

    resolution: int
    domain_m: tuple[float, float, float] = (DOMAIN_M, DOMAIN_M, DOMAIN_M)
    origin_m: tuple[float, float, float] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.origin_m is None:
            object.__setattr__(self, "origin_m", tuple(-0.5 * d for d in self.domain_m))
        if int(self.resolution) < 8:
            raise ValueError(f"resolution: expected an integer >= 8, got {self.resolution}")

    @property
    def voxel_m(self) -> float:
        """Voxel edge length (m); the grid is cubic."""
        return float(self.domain_m[0]) / self.resolution

    def centres(self, axis: int) -> np.ndarray:
        """Voxel-centre coordinates (R,) along ``axis`` (m)."""
        return self.origin_m[axis] + (np.arange(self.resolution) + 0.5) * self.voxel_m

    def points(self) -> np.ndarray:
        """All voxel centres, (R, R, R, 3) float64 metres, axis order (x, y, z)."""
        xs, ys, zs = (self.centres(a) for a in range(3))
        return np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1)

    def index_of(self, p: np.ndarray) -> tuple[int, int, int]:
        """Index of the voxel containing point ``p`` (3,) metres, clipped to the grid."""
        idx = np.floor((np.asarray(p, float) - np.asarray(self.origin_m)) / self.voxel_m)
        idx = np.clip(idx, 0, self.resolution - 1).astype(int)
        return int(idx[0]), int(idx[1]), int(idx[2])


def voxelise_hull(grid: Grid, hull: HullGeometry = HullGeometry(), samples: int = 5) -> np.ndarray:
    """Solid mask (R, R, R) bool of the hull on ``grid``.

    A voxel is solid when at least half of ``samples**3`` sub-points inside it lie in hull
    material, or when it contains a point of the hull axis that lies in hull material. The second
    rule keeps the hull present and port/starboard symmetric at coarse grids, where a 2.2 m beam is
    under half a voxel (32^3: 4.8 m voxels).
    """
    R, h = grid.resolution, grid.voxel_m
    solid = np.zeros((R, R, R), dtype=bool)
    lo = np.array([hull.bow_x, -0.5 * hull.beam, -0.5 * hull.depth])
    hi = np.array([hull.stern_x, 0.5 * hull.beam, 0.5 * hull.depth])
    org = np.asarray(grid.origin_m)
    i0 = np.clip(np.floor((lo - org) / h).astype(int) - 1, 0, R - 1)
    i1 = np.clip(np.floor((hi - org) / h).astype(int) + 1, 0, R - 1)
    ranges = [np.arange(i0[a], i1[a] + 1) for a in range(3)]
    sub = (np.arange(samples) + 0.5) / samples
    fill = np.zeros([len(r) for r in ranges])
    for a in sub:
        for b in sub:
            for c in sub:
                pts = np.stack(
                    np.meshgrid(
                        org[0] + (ranges[0] + a) * h,
                        org[1] + (ranges[1] + b) * h,
                        org[2] + (ranges[2] + c) * h,
                        indexing="ij",
                    ),
                    axis=-1,
                )
                fill += hull.inside_hull(pts)
    block = fill / samples**3 >= 0.5
    solid[np.ix_(*ranges)] = block
    # Hull-axis rule: closed voxel boxes, so an axis on a voxel corner marks all voxels touching it.
    xs = np.linspace(hull.bow_x, hull.stern_x, 4 * int(np.ceil(hull.length / h)) + 8)
    axis_pts = np.stack([xs, np.zeros_like(xs), np.zeros_like(xs)], axis=-1)
    axis_pts = axis_pts[hull.inside_hull(axis_pts)]
    eps = 1e-9
    for p in axis_pts:
        f = (p - org) / h
        lo_i = np.floor(f - eps).astype(int)
        hi_i = np.floor(f + eps).astype(int)
        for i in range(lo_i[0], hi_i[0] + 1):
            for j in range(lo_i[1], hi_i[1] + 1):
                for k in range(lo_i[2], hi_i[2] + 1):
                    if 0 <= i < R and 0 <= j < R and 0 <= k < R:
                        solid[i, j, k] = True
    return solid


def goal_voxel(grid: Grid, solid: np.ndarray, hull: HullGeometry = HullGeometry()) -> tuple[int, int, int]:
    """The traversable voxel at the centre of the bay opening (docs/synthetic_wakes.md, frame and geometry).

    The voxel containing the opening's centre point; if the hull voxelisation made it solid, the
    first traversable voxel below it (the bay is open from below).
    """
    i, j, k = grid.index_of(hull.bay_opening_centre)
    while k >= 0 and solid[i, j, k]:
        k -= 1
    if k < 0:
        raise ValueError("goal_index: no traversable voxel below the bay opening")
    return i, j, k
