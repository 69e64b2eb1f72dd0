"""The wall treatment of a solved case: y+ on a patch, area-weighted, and the share of the wetted
area inside the wall-function band.

Face areas come from the case's own mesh (``constant/polyMesh``: points and the compact face
list, ASCII or binary, read with foamlib); y+ from the ``yPlus`` field the solver's function
object wrote (its boundary values on the patch, one per face, y+ = y u_tau / nu at the wall cell
centre).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BAND = (30.0, 300.0)  # standard wall functions: the log layer (the paper's band)


@dataclass(frozen=True)
class YPlus:
    """y+ over one patch: ``mean`` (area-weighted), ``in_band`` (area fraction in ``band``),
    ``p05``/``p95`` (area-weighted 5th and 95th percentiles), ``faces`` and ``area_m2``."""

    mean: float
    in_band: float
    p05: float
    p95: float
    faces: int
    area_m2: float
    band: tuple[float, float] = BAND

    def as_record(self) -> dict:
        return {
            "yplus_mean": round(self.mean, 2),
            "yplus_in_band": round(self.in_band, 4),
            "yplus_p05": round(self.p05, 2),
            "yplus_p95": round(self.p95, 2),
            "yplus_band": list(self.band),
            "wetted_area_m2": round(self.area_m2, 4),
        }


def patch_range(boundary_file: Path, patch: str) -> tuple[int, int]:
    """(startFace, nFaces) of ``patch`` in a polyMesh ``boundary`` file."""
    text = Path(boundary_file).read_text(errors="replace")
    m = re.search(rf"^\s*{re.escape(patch)}\s*\{{(.*?)\}}", text, re.M | re.S)
    if m is None:
        raise ValueError(f"{boundary_file}: no patch {patch!r}")
    body = m.group(1)
    start = int(re.search(r"startFace\s+(\d+);", body).group(1))
    n = int(re.search(r"nFaces\s+(\d+);", body).group(1))
    return start, n


def face_areas(poly_mesh: Path, patch: str) -> np.ndarray:
    """Areas (n,) m^2 of the faces of ``patch``: each polygon as a fan of triangles."""
    from foamlib import FoamFile

    poly_mesh = Path(poly_mesh)
    start, n = patch_range(poly_mesh / "boundary", patch)
    points = np.asarray(FoamFile(poly_mesh / "points")[None], dtype=np.float64)
    faces = FoamFile(poly_mesh / "faces")[None]
    if isinstance(faces, tuple) and len(faces) == 2:  # faceCompactList: (offsets, labels)
        offsets, labels = (np.asarray(a, dtype=np.int64) for a in faces)
        polys = [labels[offsets[i] : offsets[i + 1]] for i in range(start, start + n)]
    else:
        polys = [np.asarray(f, dtype=np.int64) for f in list(faces)[start : start + n]]
    areas = np.empty(n)
    for i, f in enumerate(polys):
        p = points[f]
        areas[i] = 0.5 * np.linalg.norm(np.cross(p[1:-1] - p[0], p[2:] - p[0]).sum(axis=0))
    return areas


def weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cum, q * cum[-1])])


def yplus_on_patch(case: Path, time_dir: Path, patch: str = "hull", band=BAND) -> YPlus:
    """Area-weighted y+ statistics of ``patch`` from ``time_dir/yPlus`` and the case's mesh."""
    from foamlib import FoamFieldFile

    yplus = np.asarray(FoamFieldFile(Path(time_dir) / "yPlus").boundary_field[patch]["value"], dtype=np.float64)
    poly = Path(case) / "constant" / "polyMesh"
    areas = face_areas(poly, patch)
    if yplus.shape != areas.shape:
        raise ValueError(f"{time_dir / 'yPlus'}: {yplus.size} values on {patch!r}, the mesh has {areas.size} faces")
    inside = (yplus >= band[0]) & (yplus <= band[1])
    return YPlus(
        mean=float(np.average(yplus, weights=areas)),
        in_band=float(areas[inside].sum() / areas.sum()),
        p05=weighted_quantile(yplus, areas, 0.05),
        p95=weighted_quantile(yplus, areas, 0.95),
        faces=int(areas.size),
        area_m2=float(areas.sum()),
        band=tuple(band),
    )
