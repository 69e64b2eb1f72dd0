"""Grid convergence: Richardson extrapolation and the grid convergence index of Celik et al.
(2008), "Procedure for estimation and reporting of uncertainty due to discretization in CFD
applications", ASME J. Fluids Eng. 130:078001.

Three solutions phi_1 (fine), phi_2, phi_3 (coarse) on meshes of representative cell size
h_i = (V / N_i)^(1/3) (m); the refinement ratios r21 = h2 / h1 and r32 = h3 / h2 should exceed
1.3. The apparent order p solves

    p = | ln|e32 / e21| + q(p) | / ln r21,   q(p) = ln((r21^p - s) / (r32^p - s)),   s = sign(e32 / e21)

by fixed-point iteration (e21 = phi2 - phi1, e32 = phi3 - phi2); then

    phi_ext = (r21^p phi1 - phi2) / (r21^p - 1),   e_a = |phi1 - phi2| / |phi1|,
    GCI_fine = 1.25 e_a / (r21^p - 1)   (a fraction of phi1; the uncertainty of the fine solution).

Oscillatory convergence (s < 0) is reported as such; the GCI is then the procedure's estimate of
its bound with the same formula. The GCI of a coarser mesh (the medium, e.g. the dataset's) is
the same formula on the pair (2, 3) with its own ratio: GCI_32 = 1.25 |phi2 - phi3| / |phi2| / (r32^p - 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GridConvergence:
    """Celik's quantities for one monitored value; ``gci_fine`` / ``gci_medium`` are fractions."""

    h: tuple[float, float, float]
    phi: tuple[float, float, float]
    r21: float
    r32: float
    order: float
    oscillatory: bool
    extrapolated: float
    error_approx: float
    error_extrapolated: float
    gci_fine: float
    gci_medium: float
    converged_order: bool  # the fixed point was found


def representative_size(volume_m3: float, cells: int) -> float:
    """h = (V / N)^(1/3) in m for a mesh of ``cells`` cells filling ``volume_m3``."""
    if cells <= 0 or volume_m3 <= 0:
        raise ValueError(f"representative_size: expected a positive volume and cell count, got {volume_m3}, {cells}")
    return (volume_m3 / cells) ** (1.0 / 3.0)


def grid_convergence(
    h: tuple[float, float, float], phi: tuple[float, float, float], max_iter: int = 200, tol: float = 1e-10
) -> GridConvergence:
    """Celik's procedure for sizes ``h`` (fine to coarse, m) and solutions ``phi`` on them."""
    h1, h2, h3 = (float(x) for x in h)
    p1, p2, p3 = (float(x) for x in phi)
    if not (0 < h1 < h2 < h3):
        raise ValueError(f"grid_convergence: expected cell sizes fine to coarse, 0 < h1 < h2 < h3, got {h}")
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = p2 - p1, p3 - p2
    if e21 == 0 or e32 == 0:
        raise ValueError(f"grid_convergence: two meshes give the same value ({phi}); the order is undefined")
    s = math.copysign(1.0, e32 / e21)
    ratio = abs(e32 / e21)
    p, found = abs(math.log(ratio)) / math.log(r21), False
    for _ in range(max_iter):
        num, den = r21**p - s, r32**p - s
        q = math.log(num / den) if num > 0 and den > 0 else 0.0
        new = abs(math.log(ratio) + q) / math.log(r21)
        if abs(new - p) < tol:
            p, found = new, True
            break
        p = new
    p = max(p, 1e-6)
    ext = (r21**p * p1 - p2) / (r21**p - 1)
    ea21 = abs((p1 - p2) / p1) if p1 else math.inf
    ea32 = abs((p2 - p3) / p2) if p2 else math.inf
    return GridConvergence(
        h=(h1, h2, h3),
        phi=(p1, p2, p3),
        r21=r21,
        r32=r32,
        order=p,
        oscillatory=s < 0,
        extrapolated=ext,
        error_approx=ea21,
        error_extrapolated=abs((ext - p1) / ext) if ext else math.inf,
        gci_fine=1.25 * ea21 / (r21**p - 1),
        gci_medium=1.25 * ea32 / (r32**p - 1),
        converged_order=found,
    )
