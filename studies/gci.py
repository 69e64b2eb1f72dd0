"""Verification of the dataset's case: three systematically refined meshes, Richardson
extrapolation and the grid convergence index (Celik et al. 2008) of the drag and of the
cfd-vs-current energy saving at 128^3.

    python -m studies.gci [--speed 2] [--angles 0,30] [--backgrounds 32,42,55]
        [--propeller calibrated|none] [--cases outputs/gci] [--out docs/results/rans/rans_gci.csv] [--workers 2]

Each mesh is the dataset's (``--mesh medium``, its layers and disk) with ``background_cells``
blockMesh cells per side: every octree level, and so every cell, scales by 32 / n (ratios
42 / 32 = 1.31 and 55 / 42 = 1.31 >= Celik's 1.3; or 24 / 18 = 1.33 and 32 / 24 = 1.33 with
``--backgrounds 18,24,32``, the dataset's mesh the finest); the prism layers keep their first
thickness (the wall function's y+ is what the layer rule fixes). The representative size is
h = (V / N)^(1/3) over the domain. One row per heading and monitored quantity, with the GCI of
the fine mesh and of the dataset's (background 32) mesh.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from surrogates.atomic import atomic_path
from surrogates.cli import run_cli
from surrogates.data.geometry import Grid, goal_voxel, voxelise_hull
from surrogates.data.ranges import parse_range
from surrogates.data.rans.build import run_conditions
from surrogates.data.rans.case import BACKGROUND_CELLS, DOMAIN_M, CaseSettings
from surrogates.data.rans.conditions import condition_name
from surrogates.data.rans.gci import grid_convergence, representative_size
from surrogates.data.rans.propulsion import calibrated_propeller

COLUMNS = (
    "speed_m_s",
    "angle_deg",
    "quantity",
    "cells_fine",
    "cells_mid",
    "cells_coarse",
    "phi_fine",
    "phi_mid",
    "phi_coarse",
    "r21",
    "r32",
    "order",
    "oscillatory",
    "extrapolated",
    "gci_fine_pct",
    "gci_dataset_pct",
)


def saving_at_128(case: Path, speed: float, angle: float) -> float:
    """The cfd-vs-current energy saving (%) at 128^3 on a solved case's voxels (36 starts)."""
    from studies.rans_checks import cfd_saving

    grid = Grid(128)
    solid = voxelise_hull(grid)
    with np.load(case / "voxels.npz") as z:
        v = z["speed_128"].astype(np.float64)
    return cfd_saving(v, solid, goal_voxel(grid, solid), speed, angle, grid.voxel_m)


def gci_rows(records: dict, backgrounds: list[int], speed: float, angles: list[float], savings: dict) -> list[dict]:
    """One row per (heading, quantity) from the solved records ``records[(n, angle)]``; meshes
    fine to coarse are the backgrounds largest to smallest. ``gci_dataset_pct`` is the GCI of the
    dataset's mesh (background 32): Celik's fine-grid GCI when it is the finest, the medium one's
    when it is the middle, empty otherwise."""
    order = sorted(backgrounds, reverse=True)
    at = order.index(BACKGROUND_CELLS) if BACKGROUND_CELLS in order else None
    rows = []
    for a in angles:
        recs = [records[(n, a)] for n in order]
        h = tuple(representative_size(DOMAIN_M**3, r["cells"]) for r in recs)
        for q, phi in (
            ("drag_n", tuple(r["drag_n"] for r in recs)),
            ("cfd_saving_pct_128", tuple(savings[(n, a)] for n in order)),
        ):
            g = grid_convergence(h, phi)
            rows.append(
                {
                    "speed_m_s": speed,
                    "angle_deg": a,
                    "quantity": q,
                    **{f"cells_{k}": r["cells"] for k, r in zip(("fine", "mid", "coarse"), recs)},
                    **{f"phi_{k}": round(v, 4) for k, v in zip(("fine", "mid", "coarse"), phi)},
                    "r21": round(g.r21, 3),
                    "r32": round(g.r32, 3),
                    "order": round(g.order, 3),
                    "oscillatory": g.oscillatory,
                    "extrapolated": round(g.extrapolated, 4),
                    "gci_fine_pct": round(100 * g.gci_fine, 3),
                    "gci_dataset_pct": {0: round(100 * g.gci_fine, 3), 1: round(100 * g.gci_medium, 3)}.get(at, ""),
                }
            )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.gci", description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--angles", default="0,30")
    ap.add_argument("--backgrounds", default="32,42,55")
    ap.add_argument("--propeller", choices=("calibrated", "none"), default="calibrated")
    ap.add_argument("--cases", default="outputs/gci")
    ap.add_argument("--out", default="docs/results/rans/rans_gci.csv")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    return run_cli(lambda: _run(a), "python -m studies.gci")


def _run(a) -> int:
    angles = [float(x) for x in parse_range(a.angles, "angles")]
    backgrounds = sorted(int(x) for x in a.backgrounds.split(","))
    if len(backgrounds) != 3:
        raise ValueError(f"--backgrounds: expected three meshes, got {a.backgrounds!r}")
    prop = calibrated_propeller() if a.propeller == "calibrated" else None
    records, savings = {}, {}
    for n in backgrounds:
        settings = replace(CaseSettings(mesh="medium"), propeller=prop, background_cells=n)
        root = Path(a.cases) / f"background{n}"
        res = run_conditions(root, [(a.speed, x) for x in angles], settings, workers=a.workers, resolutions=(128,))
        for x in angles:
            rec = res.records.get((a.speed, x))
            if not isinstance(rec, dict) or not rec.get("converged"):
                raise RuntimeError(f"{root}: U={a.speed:g} m/s, {x:g} deg did not converge: {rec}")
            records[(n, x)] = rec
            savings[(n, x)] = saving_at_128(root / settings.mesh / condition_name(a.speed, x), a.speed, x)
            print(
                f"background {n}: {x:g} deg, {rec['cells']} cells, drag {rec['drag_n']:.1f} N, "
                f"saving {savings[(n, x)]:.3f} %",
                flush=True,
            )
    rows = gci_rows(records, backgrounds, a.speed, angles, savings)
    with atomic_path(a.out) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(
            f"{r['angle_deg']:g} deg {r['quantity']}: {r['phi_fine']} / {r['phi_mid']} / {r['phi_coarse']}, "
            f"p {r['order']}, GCI fine {r['gci_fine_pct']} %, dataset mesh {r['gci_dataset_pct']} %"
        )
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
