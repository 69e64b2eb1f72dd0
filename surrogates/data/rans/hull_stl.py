"""The hull of :class:`HullGeometry` as a closed, outward-oriented triangle surface (STL) for
snappyHexMesh: superellipse sections scaled along the axis, a point at the bow and a flat transom.

The dataset's surface keeps the payload bay closed (:func:`hull_triangles`: the cavity flow is
pseudo-steady and does not reach a residual target; docs/rans.md, "the bay"); the solid mask keeps
the bay voxels traversable as for every other source. :func:`hull_with_bay_triangles` is the
surface with the bay open, for the open-bay comparison (not yet a case option).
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
    t = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    pts = _section_points(hull, xs, t)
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


def _section_points(hull: HullGeometry, xs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Surface points (len(xs), len(t), 3) metres: the superellipse section at each station ``xs``
    (m, scaled by ``section_scale``; the first station a point, the bow) at ring parameters ``t``
    (rad, 0 = starboard, pi / 2 = top)."""
    s = hull.section_scale(xs)
    s[0] = 0.0  # the bow is a point
    e = 2.0 / hull.section_exponent
    cy, cz = np.cos(t), np.sin(t)
    ring_y = np.sign(cy) * np.abs(cy) ** e * 0.5 * hull.beam
    ring_z = np.sign(cz) * np.abs(cz) ** e * 0.5 * hull.depth
    pts = np.empty((len(xs), len(t), 3))
    pts[:, :, 0] = xs[:, None]
    pts[:, :, 1] = s[:, None] * ring_y[None, :]
    pts[:, :, 2] = s[:, None] * ring_z[None, :]
    return pts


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


def hull_with_bay_triangles(hull: HullGeometry = HullGeometry(), stations: int = 160, around: int = 64) -> np.ndarray:
    """Triangles (T, 3, 3) metres of the hull with its payload bay open: the closed surface of
    :func:`hull_triangles` with the bottom cut out over the bay's footprint (``bay_length`` x
    ``bay_width``, centred ``bay_centre_from_bow`` from the bow) and the cavity's walls and ceiling
    (``bay_depth`` above the keel) added, so the surface stays closed and outward.

    The bay lies on the parallel middle body (full section), where the bottom is the same curve at
    every station; stations are added at the bay's two ends and ring points where the bottom
    crosses y = +-bay_width / 2, so the cut follows mesh edges and every edge keeps two faces."""
    x0 = hull.bow_x + hull.bay_centre_from_bow - 0.5 * hull.bay_length
    x1 = x0 + hull.bay_length
    if not (hull.bow_x + hull.nose_length <= x0 and x1 <= hull.stern_x - hull.tail_length):
        raise ValueError(f"bay x {x0:g}..{x1:g} m: expected it on the parallel middle body (full section)")
    half_w, e = 0.5 * hull.bay_width, 2.0 / hull.section_exponent
    if not 0 < half_w < 0.5 * hull.beam:
        raise ValueError(f"bay_width {hull.bay_width:g} m: expected less than the beam {hull.beam:g} m")
    u = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, stations)))
    xs = np.unique(np.concatenate([hull.bow_x + u * hull.length, [x0, x1]]))
    ta = np.pi + np.arccos((half_w / (0.5 * hull.beam)) ** (1.0 / e))  # bottom, y = -half_w
    tb = 2.0 * np.pi - np.arccos((half_w / (0.5 * hull.beam)) ** (1.0 / e))  # bottom, y = +half_w
    t = np.unique(np.concatenate([np.linspace(0.0, 2.0 * np.pi, around, endpoint=False), [ta, tb]]))
    ja, jb = int(np.argmin(np.abs(t - ta))), int(np.argmin(np.abs(t - tb)))
    i0, i1 = int(np.argmin(np.abs(xs - x0))), int(np.argmin(np.abs(xs - x1)))
    pts = _section_points(hull, xs, t)
    n = len(t)
    nxt = np.roll(np.arange(n), -1)
    tris = [(pts[0, 0], pts[1, nxt[j]], pts[1, j]) for j in range(n)]
    for i in range(1, len(xs) - 1):
        a, b = pts[i], pts[i + 1]
        for j in range(n):
            if i0 <= i < i1 and ja <= j < jb:
                continue  # the bay's opening
            tris.append((a[j], a[nxt[j]], b[nxt[j]]))
            tris.append((a[j], b[nxt[j]], b[j]))
    centre = np.array([xs[-1], 0.0, 0.0])
    tris += [(centre, pts[-1, j], pts[-1, nxt[j]]) for j in range(n)]
    outer = _orient_outward(np.asarray(tris))
    top = -0.5 * hull.depth + hull.bay_depth

    def up(p):  # the point straight above p on the ceiling
        return np.array([p[0], p[1], top])

    walls = []
    for i in range(i0, i1):  # side walls (y = -+half_w) and ceiling, one strip per station interval
        for j in (ja, jb):
            p, q = pts[i, j], pts[i + 1, j]
            walls += [(p, q, up(q)), (p, up(q), up(p))]
        walls += [
            (up(pts[i, ja]), up(pts[i + 1, ja]), up(pts[i + 1, jb])),
            (up(pts[i, ja]), up(pts[i + 1, jb]), up(pts[i, jb])),
        ]
    for i in (i0, i1):  # end walls: the bottom curve up to the ceiling, fanned from the wall's middle
        rim = [pts[i, j] for j in range(ja, jb + 1)] + [up(pts[i, jb]), up(pts[i, ja])]
        mid = np.mean(rim, axis=0)
        walls += [(mid, rim[k], rim[(k + 1) % len(rim)]) for k in range(len(rim))]
    inner = np.asarray(walls)
    # the walls face the cavity: their normals point away from the bay's centre, into the hull
    # material seen from the fluid, i.e. opposite to (centroid - bay centre)
    bay_centre = np.array([0.5 * (x0 + x1), 0.0, 0.5 * (top + pts[i0, ja, 2])])
    normals = np.cross(inner[:, 1] - inner[:, 0], inner[:, 2] - inner[:, 0])
    flip = np.einsum("ij,ij->i", normals, inner.mean(axis=1) - bay_centre) > 0
    inner[flip] = inner[flip][:, ::-1]
    return np.concatenate([outer, inner])


def bay_cavity_volume(hull: HullGeometry = HullGeometry(), samples: int = 4001) -> float:
    """Volume (m^3) of the hull material the open bay removes: its footprint, from the hull's
    bottom curve up to the ceiling ``bay_depth`` above the keel."""
    half_w, n = 0.5 * hull.bay_width, hull.section_exponent
    y = np.linspace(-half_w, half_w, samples)
    z_bottom = -0.5 * hull.depth * (1.0 - np.abs(y / (0.5 * hull.beam)) ** n) ** (1.0 / n)
    top = -0.5 * hull.depth + hull.bay_depth
    return float(hull.bay_length * np.trapezoid(top - z_bottom, y))
