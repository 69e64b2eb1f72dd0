"""The hull of :class:`HullGeometry` as a closed, outward-oriented triangle surface (STL) for
snappyHexMesh: superellipse sections scaled along the axis, a point at the bow and a flat transom.

The payload bay is not cut into this surface: the cavity flow is pseudo-steady and does not reach
a residual target (docs/rans.md, "the bay"); the solid mask keeps the bay voxels traversable as
for every other source.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..geometry import HullGeometry


def hull_triangles(hull: HullGeometry = HullGeometry(), stations: int = 160, around: int = 64) -> np.ndarray:
    """Triangles (T, 3, 3) metres of the closed hull surface, counter-clockwise seen from outside.

    ``stations`` axial sections (cosine-clustered towards bow and stern, where the section
    changes fastest) and ``around`` points per section."""
    if stations < 4 or around < 8:
        raise ValueError(f"stations >= 4 and around >= 8 expected, got {stations}, {around}")
    u = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, stations)))
    xs = hull.bow_x + u * hull.length
    s = hull.section_scale(xs)
    s[0] = 0.0  # the bow is a point
    t = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    e = 2.0 / hull.section_exponent
    cy, cz = np.cos(t), np.sin(t)
    ring_y = np.sign(cy) * np.abs(cy) ** e * 0.5 * hull.beam
    ring_z = np.sign(cz) * np.abs(cz) ** e * 0.5 * hull.depth
    pts = np.empty((stations, around, 3))
    pts[:, :, 0] = xs[:, None]
    pts[:, :, 1] = s[:, None] * ring_y[None, :]
    pts[:, :, 2] = s[:, None] * ring_z[None, :]
    tris = []
    nxt = np.roll(np.arange(around), -1)
    # bow fan: the first ring is the tip repeated
    tip = pts[0, 0]
    for j in range(around):
        tris.append((tip, pts[1, nxt[j]], pts[1, j]))
    for i in range(1, stations - 1):
        a, b = pts[i], pts[i + 1]
        for j in range(around):
            k = nxt[j]
            tris.append((a[j], a[k], b[k]))
            tris.append((a[j], b[k], b[j]))
    # transom: a flat cap facing +x
    centre = np.array([xs[-1], 0.0, 0.0])
    last = pts[-1]
    for j in range(around):
        tris.append((centre, last[j], last[nxt[j]]))
    tri = np.asarray(tris, dtype=np.float64)
    return _orient_outward(tri)


def _orient_outward(tri: np.ndarray) -> np.ndarray:
    """Flip the winding if the signed volume is negative (the parametrisation's handedness)."""
    return tri[:, ::-1] if enclosed_volume(tri) < 0 else tri


def enclosed_volume(tri: np.ndarray) -> float:
    """Signed volume (m^3) enclosed by triangles (T, 3, 3): positive for outward normals."""
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def write_stl(path: str | Path, tri: np.ndarray, name: str = "hull") -> Path:
    """ASCII STL of triangles (T, 3, 3) metres, solid ``name`` (the patch name snappy gives it)."""
    path = Path(path)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    lines = [f"solid {name}"]
    for nv, t in zip(n, tri):
        lines.append(f" facet normal {nv[0]:.6e} {nv[1]:.6e} {nv[2]:.6e}\n  outer loop")
        lines.extend(f"   vertex {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in t)
        lines.append("  endloop\n endfacet")
    lines.append(f"endsolid {name}\n")
    path.write_text("\n".join(lines))
    return path


def section_area(hull: HullGeometry, scale: float = 1.0) -> float:
    """Area (m^2) of the superellipse section at ``scale`` of the full section."""
    from math import gamma

    n = hull.section_exponent
    return 4.0 * (0.5 * hull.beam * scale) * (0.5 * hull.depth * scale) * gamma(1 + 1 / n) ** 2 / gamma(1 + 2 / n)


def hull_volume(hull: HullGeometry = HullGeometry(), samples: int = 20001) -> float:
    """Volume (m^3) of the closed hull (bay not cut), by integrating section areas along x."""
    xs = np.linspace(hull.bow_x, hull.stern_x, samples)
    return float(np.trapezoid(section_area(hull) * hull.section_scale(xs) ** 2, xs))
