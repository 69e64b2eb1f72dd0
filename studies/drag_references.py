"""Drag references for the RANS hull: the ITTC-57 friction line, Hoerner's streamlined body of
revolution with a flat transom's base drag, and the per-speed drag table held against them."""

from __future__ import annotations

import math

import numpy as np

from surrogates.data.geometry import HullGeometry


def ittc57(reynolds: float) -> float:
    """ITTC-1957 model-ship correlation line: skin-friction coefficient on the wetted area."""
    return 0.075 / (math.log10(reynolds) - 2.0) ** 2


def hoerner_body_cd(reynolds: float, length: float, diameter: float) -> float:
    """Hoerner (Fluid-Dynamic Drag, 1965, ch. 6) streamlined body of revolution, on the frontal
    area: C_D = C_f (3 l/d + 4.5 (d/l)^0.5 + 21 (d/l)^2)."""
    r = diameter / length
    return ittc57(reynolds) * (3.0 / r + 4.5 * r**0.5 + 21.0 * r**2)


def wetted_area(hull: HullGeometry = HullGeometry()) -> float:
    from surrogates.data.rans.hull_stl import hull_triangles

    tri = hull_triangles(hull)
    return float(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


def drag_table(provenance: list[dict], hull: HullGeometry = HullGeometry()) -> list[dict]:
    """Cd (frontal-area based, along the inflow) of the 0 deg conditions against the references."""
    from surrogates.data.rans.hull_stl import section_area

    area = section_area(hull)
    d_eq = math.sqrt(4 * area / math.pi)
    transom = section_area(hull, hull.tail_radius / (0.5 * min(hull.beam, hull.depth)))
    s_wet = wetted_area(hull)
    rows = []
    for p in sorted(
        (p for p in provenance if abs(p["angle"]) < 1e-6 and p.get("cd") is not None), key=lambda p: p["speed"]
    ):
        re = p["speed"] * hull.length / 1e-6
        body = hoerner_body_cd(re, hull.length, d_eq)
        base = 0.1 * transom / area  # base pressure coefficient about -0.1 on the flat transom (Hoerner ch. 3)
        rows.append(
            {
                "speed": p["speed"],
                "reynolds": re,
                "cd": p["cd"],
                "hoerner_body": body,
                "hoerner_with_transom": body + base,
                "friction_ittc": ittc57(re) * s_wet / area,
                "ratio": p["cd"] / (body + base),
            }
        )
    return rows
