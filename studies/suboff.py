"""Validation of the RANS engine on DARPA SUBOFF (bare hull AFF-1) against its tow-tank resistance.

    python -m studies.suboff [--speeds 3.051,5.144,7.161,9.152] [--level 5] [--first-layer 0.001]
        [--cases outputs/suboff] [--out docs/results/rans/suboff_resistance.csv]

The dataset's case (surrogates/data/rans/template: SIMPLEC, k-omega SST, Spalding's wall function,
the same schemes, solvers and freestream boundaries, prism layers sized for y+ 30-300) around
the SUBOFF hull (surrogates/data/rans/suboff.py, Groves, Huang and Chang 1989) at model scale,
L = 4.356 m, in a domain sized for it: a quarter of a box 1 L ahead of the nose, 2.1 L behind
the tail and 5.9 D out, the two planes through the axis symmetry planes (the body and the flow at
0 deg have both mirror symmetries; forces are four times the quarter's). Fresh water at 15 C
(rho 999.1 kg/m^3, nu 1.139e-6 m^2/s: ITTC 7.5-02-01-03), the towing tank's fluid.

Reference: H.-L. Liu and T. T. Huang, "Summary of DARPA SUBOFF Experimental Program Data",
CRDKNSWC/HD-1298-11, 1998, model 5470, bare hull, as tabulated in the literature (REFERENCE_N).
The table gives the total, its friction and pressure parts from the solver, the ITTC-57 friction
line for scale, and y+ on the hull (area-weighted).
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import shutil
import sys
import time
from pathlib import Path

from surrogates.atomic import atomic_path
from surrogates.cli import run_cli
from surrogates.data.ranges import parse_range
from surrogates.data.rans import case as case_mod
from surrogates.data.rans.hull_stl import write_stl
from surrogates.data.rans.solver import check_mesh, latest_time, read_table, require_openfoam, run_step
from surrogates.data.rans.suboff import LENGTH_M, suboff_triangles, wetted_area_m2
from surrogates.data.rans.turbulence import use_realizable_ke
from surrogates.data.rans.wall import yplus_on_patch

RHO_FRESH = 999.1  # kg/m^3 at 15 C
NU_FRESH = 1.139e-6  # m^2/s at 15 C
REFERENCE_N = {3.051: 102.3, 5.144: 283.8, 6.096: 389.2, 7.161: 526.6, 8.231: 675.6, 9.152: 821.1}
QUARTER = 4.0  # the domain is a quarter: forces x 4
COLUMNS = (
    "speed_m_s",
    "reference_n",
    "computed_n",
    "error_pct",
    "yplus_mean",
    "cells",
    "friction_n",
    "pressure_n",
    "ittc57_friction_n",
    "yplus_in_band",
    "layer_faces_extruded",
    "iterations",
    "wall_s",
)


def ittc57_friction_n(speed: float, area: float = None) -> float:
    area = wetted_area_m2() if area is None else area
    re_l = speed * LENGTH_M / NU_FRESH
    return 0.5 * RHO_FRESH * speed**2 * area * 0.075 / (math.log10(re_l) - 2) ** 2


def _block_mesh() -> str:
    # quarter box y >= 0, z >= 0; 0.5 m background cells
    return """FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }
convertToMeters 1;
vertices ( (-4.5 0 0) (13.5 0 0) (13.5 3 0) (-4.5 3 0) (-4.5 0 3) (13.5 0 3) (13.5 3 3) (-4.5 3 3) );
blocks ( hex (0 1 2 3 4 5 6 7) (36 6 6) simpleGrading (1 1 1) );
boundary
(
    farfield { type patch; faces ( (4 5 6 7) (0 4 7 3) (1 2 6 5) (3 7 6 2) ); }
    symZ { type symmetryPlane; faces ( (0 3 2 1) ); }
    symY { type symmetryPlane; faces ( (0 1 5 4) ); }
);
"""


def _snappy(level: int, first: float) -> str:
    """The dataset template's snappyHexMeshDict with SUBOFF's geometry, regions and layers."""
    text = (case_mod.TEMPLATE / "system" / "snappyHexMeshDict").read_text()
    geometry = """geometry
{
    hull.stl { type triSurfaceMesh; name hull; }
    hullBox { type searchableBox; min (-0.4 -0.6 -0.6); max (5.2 0.6 0.6); }
    wake { type searchableCylinder; point1 (3.5 0 0); point2 (13.5 0 0); radius 0.5; }
    outerBox { type searchableBox; min (-2 -1.5 -1.5); max (13.5 1.5 1.5); }
}"""
    regions = f"""refinementRegions
    {{
        hull {{ mode distance; levels ((0.06 {level}) (0.25 {level - 1})); }}
        hullBox {{ mode inside; levels ((1e15 {level - 2})); }}
        wake {{ mode inside; levels ((1e15 {level - 2})); }}
        outerBox {{ mode inside; levels ((1e15 1)); }}
    }}"""
    text = re.sub(r"geometry\n\{.*?\n\}", geometry, text, count=1, flags=re.S)
    text = re.sub(r"refinementRegions\n    \{.*?\n    \}", regions, text, count=1, flags=re.S)
    band = case_mod.LAYER_BANDS[1]  # the dataset's layer rule: its layer count and expansion, the first layer for y+
    values = {
        "ADD_LAYERS": "true",
        "N_LAYERS": str(band.layers),
        "FIRST_LAYER": f"{first:g}",
        "EXPANSION": f"{band.expansion:g}",
        "MIN_LAYER": f"{0.25 * first:g}",
        "HULL_LEVEL": str(level),
        "INSIDE": "-3.1234 2.4321 2.5678",
    }
    # SUBOFF's ends are resolved by its surface level already (16 cells per radius): no extra region
    return case_mod.render(text, values, "system/snappyHexMeshDict (SUBOFF)")


def write_case(folder: Path, speed: float, level: int = 5, first: float = 0.001, turbulence: str = "kOmegaSST") -> Path:
    """A SUBOFF case folder at ``speed`` m/s: the dataset template's solver files, SUBOFF's mesh."""
    folder = Path(folder)
    if folder.exists():
        shutil.rmtree(folder)
    settings = case_mod.CaseSettings(residual=1e-5, max_iterations=1000, layers=True)
    values = {
        **case_mod.flow_values(speed, 0.0, settings),
        **case_mod.mesh_values(0.0, case_mod.MESHES["medium"]),
        "LREF": f"{LENGTH_M:.5f}",
        "AREF": f"{wetted_area_m2():.5f}",
        "NU": f"{NU_FRESH:g}",
        "RHO": f"{RHO_FRESH:g}",
    }
    case_mod.write_template(folder, values, ("system", "constant", "0"))
    if turbulence == "realizableKE":
        use_realizable_ke(folder, case_mod.inflow_epsilon(speed))
    (folder / "system" / "blockMeshDict").write_text(_block_mesh())
    (folder / "system" / "snappyHexMeshDict").write_text(_snappy(level, first))
    tri = folder / "constant" / "triSurface"
    tri.mkdir(parents=True, exist_ok=True)
    write_stl(tri / "hull.stl", suboff_triangles(240, 72))
    for f in (folder / "0").iterdir():  # the symmetry planes in every field
        f.write_text(
            f.read_text().replace("boundaryField\n{", 'boundaryField\n{\n    "sym.*" { type symmetryPlane; }', 1)
        )
    ctrl = folder / "system" / "controlDict"
    text = ctrl.read_text().rstrip()
    ctrl.write_text(
        text[:-1]
        + f"""    forces
    {{
        type forces; libs (forces); writeControl timeStep; writeInterval 1; log no;
        patches (hull); rho rhoInf; rhoInf {RHO_FRESH:g}; CofR (0 0 0);
    }}
}}
"""
    )
    return folder


def solve(folder: Path, speed: float, level: int, first: float, turbulence: str = "kOmegaSST") -> dict:
    t0 = time.perf_counter()
    write_case(folder, speed, level, first, turbulence)
    run_step(folder, "blockMesh")
    run_step(folder, "snappyHexMesh", "-overwrite")
    cells = check_mesh(folder)["cells"]
    run_step(folder, "simpleFoam")
    names, rows = read_table(next((folder / "postProcessing" / "forces").glob("*/force.dat")))
    last = rows[-1]
    vec = re.findall(r"\(([^)]*)\)", " ".join(last[1:]))
    total, pressure, viscous = (QUARTER * float(v.split()[0]) for v in vec[:3])
    from surrogates.data.rans.meshing import layer_coverage

    yp = yplus_on_patch(folder, latest_time(folder))
    ref = REFERENCE_N.get(round(speed, 3))
    layers = layer_coverage(folder / "log.snappyHexMesh") or {}
    return {
        "speed_m_s": speed,
        "reference_n": ref,
        "computed_n": round(total, 2),
        "error_pct": None if ref is None else round(100 * (total / ref - 1), 2),
        "yplus_mean": round(yp.mean, 1),
        "cells": cells,
        "friction_n": round(viscous, 2),
        "pressure_n": round(pressure, 2),
        "ittc57_friction_n": round(ittc57_friction_n(speed), 2),
        "yplus_in_band": round(yp.in_band, 4),
        "layer_faces_extruded": layers.get("faces_extruded"),
        "iterations": int(float(last[0])),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.suboff", description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", default="3.051,5.144,7.161,9.152")
    ap.add_argument("--level", type=int, default=5, help="refinement level at the hull (0.5 m / 2^level cells)")
    ap.add_argument("--first-layer", type=float, default=0.001, help="first prism layer (m): y+ 50-140 at 3-9 m/s")
    ap.add_argument("--cases", default="outputs/suboff")
    ap.add_argument(
        "--turbulence",
        choices=case_mod.TURBULENCE_MODELS,
        default="kOmegaSST",
        help="the dataset's k-omega SST or the paper's realizable k-epsilon (standard wall functions)",
    )
    ap.add_argument("--out", default="docs/results/rans/suboff_resistance.csv")
    a = ap.parse_args(argv)
    return run_cli(lambda: _run(a), "python -m studies.suboff")


def _run(a) -> int:
    require_openfoam()
    rows = []
    for s in parse_range(a.speeds, "speeds"):
        tag = "" if a.turbulence == "kOmegaSST" else f"_{a.turbulence}"
        row = solve(Path(a.cases) / f"U{float(s):.3f}_L{a.level}{tag}", float(s), a.level, a.first_layer, a.turbulence)
        rows.append(row)
        print(", ".join(f"{k} {row[k]}" for k in COLUMNS))
    out = Path(a.out)
    with atomic_path(out) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
