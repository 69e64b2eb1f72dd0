"""DARPA SUBOFF bare hull (AFF-1, DTRC model 5470): the analytic offsets and a closed surface.

Offsets from N. C. Groves, T. T. Huang and M. S. Chang, "Geometric Characteristics of DARPA SUBOFF
Models (DTRC Model Nos. 5470 and 5471)", DTRC/SHD-1298-01, 1989, in feet from the nose; the
surface here is in metres with the nose at x = 0 and the axis along +x (the flow's direction).
Model scale: length 4.356 m (14.2917 ft), maximum diameter 0.508 m (1.6667 ft).
"""

from __future__ import annotations

import numpy as np

FT = 0.3048  # m per foot
LENGTH_FT = 14.2917
R_MAX_FT = 0.8333
X_FORE_FT, X_AFT_FT, X_CAP_FT = 3.333, 10.645, 13.979
LENGTH_M = LENGTH_FT * FT
DIAMETER_M = 2 * R_MAX_FT * FT


def radius_ft(x_ft: np.ndarray) -> np.ndarray:
    """Hull radius (ft) at axial stations ``x_ft`` (ft from the nose), shape of ``x_ft``; 0 outside."""
    x = np.asarray(x_ft, dtype=np.float64)
    r = np.zeros_like(x)
    fore = (x >= 0) & (x < X_FORE_FT)
    xf = x[fore]
    inner = (
        1.126395101 * xf * (0.3 * xf - 1) ** 4
        + 0.442874707 * xf**2 * (0.3 * xf - 1) ** 3
        + 1
        - (0.3 * xf - 1) ** 4 * (1.2 * xf + 1)
    )
    r[fore] = R_MAX_FT * np.clip(inner, 0.0, None) ** (1 / 2.1)
    r[(x >= X_FORE_FT) & (x <= X_AFT_FT)] = R_MAX_FT
    aft = (x > X_AFT_FT) & (x < X_CAP_FT)
    xi = (X_CAP_FT - x[aft]) / 3.333
    rh, k0, k1 = 0.1175, 10.0, 44.6244
    inner = (
        rh**2
        + rh * k0 * xi**2
        + (20 - 20 * rh**2 - 4 * rh * k0 - k1 / 3) * xi**3
        + (-45 + 45 * rh**2 + 6 * rh * k0 + k1) * xi**4
        + (36 - 36 * rh**2 - 4 * rh * k0 - k1) * xi**5
        + (-10 + 10 * rh**2 + rh * k0 + k1 / 3) * xi**6
    )
    r[aft] = R_MAX_FT * np.sqrt(np.clip(inner, 0.0, None))
    cap = (x >= X_CAP_FT) & (x <= LENGTH_FT)
    r[cap] = rh * R_MAX_FT * np.sqrt(np.clip(1 - (3.2 * x[cap] - 44.733) ** 2, 0.0, None))
    return r


def radius_m(x_m: np.ndarray) -> np.ndarray:
    """Hull radius (m) at ``x_m`` metres from the nose."""
    return radius_ft(np.asarray(x_m, dtype=np.float64) / FT) * FT


def stations_m(n: int = 400) -> np.ndarray:
    """Axial stations (n,) m, clustered at the nose and the tail cap where the radius turns fastest."""
    u = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n)))
    return u * LENGTH_M


def wetted_area_m2(n: int = 20001) -> float:
    """Surface area (m^2) of the body of revolution: 2 pi integral of r sqrt(1 + r'^2) dx."""
    x = np.linspace(0.0, LENGTH_M, n)
    r = radius_m(x)
    ds = np.hypot(np.diff(x), np.diff(r))
    return float(np.sum(np.pi * (r[1:] + r[:-1]) * ds))


def volume_m3(n: int = 20001) -> float:
    x = np.linspace(0.0, LENGTH_M, n)
    return float(np.trapezoid(np.pi * radius_m(x) ** 2, x))


def suboff_triangles(stations: int = 400, around: int = 96) -> np.ndarray:
    """Closed outward surface (T, 3, 3) m: rings of ``around`` points at ``stations`` stations,
    both ends closed on the axis (the nose and the tail cap's tip are points)."""
    xs = stations_m(stations)
    r = radius_m(xs)
    r[0] = r[-1] = 0.0
    t = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    nxt = np.roll(np.arange(around), -1)
    tris = []
    nose, tip = np.array([xs[0], 0, 0]), np.array([xs[-1], 0, 0])

    def pt(i, j):
        return np.array([xs[i], r[i] * ring[j, 0], r[i] * ring[j, 1]])

    for j in range(around):
        tris.append((nose, pt(1, j), pt(1, nxt[j])))
        tris.append((tip, pt(stations - 2, nxt[j]), pt(stations - 2, j)))
    for i in range(1, stations - 2):
        for j in range(around):
            k = nxt[j]
            tris.append((pt(i, j), pt(i + 1, j), pt(i + 1, k)))
            tris.append((pt(i, j), pt(i + 1, k), pt(i, k)))
    from .hull_stl import _orient_outward

    return _orient_outward(np.asarray(tris, dtype=np.float64))
