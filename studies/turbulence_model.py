"""The paper's turbulence model beside the dataset's: one condition solved with realizableKE
(standard wall functions) and with kOmegaSST (Spalding's wall function) on the same mesh.

    python -m surrogates.data rans --speeds 2:2:1 --angles 0:30:30 --turbulence realizableKE \\
        --cases outputs/rans_rke --out outputs/rans_rke_128.h5
    python -m studies.turbulence_model [--sst outputs/gci/background32] [--rke outputs/rans_rke]
        [--speed 2] [--angles 0,30] [--out docs/results/rans/rans_turbulence_model.csv]

Each ``--sst`` / ``--rke`` is a ``--cases`` folder holding the solved condition (its
``provenance.json`` and ``voxels.npz``). One row per heading and model: drag along the inflow, thrust and
thrust deduction, hull y+, iterations; the wake numbers of ``studies.wake_v2`` on the 128^3 grid
(|v| / U on the axis 2-20 m behind the transom, the deficit ring and the swirl 5 m behind the
disk); the cfd-vs-current energy saving at 128^3 (36 starts); and, on the realizableKE row, the
mean and largest |v_rke - v_sst| / U over the water voxels of the 128^3 grid.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from studies.gci import saving_at_128
from studies.wake_v2 import BEHIND_M, wake_numbers
from surrogates.cli import run_cli
from surrogates.data.geometry import Grid, HullGeometry
from surrogates.data.rans.conditions import condition_name
from surrogates.data.rans.propulsion import calibrated_propeller

PROVENANCE_KEYS = ("drag_n", "thrust_n", "thrust_deduction", "yplus_mean", "yplus_in_band", "iterations", "converged")


def model_row(name: str, case: Path, speed: float, angle: float) -> tuple[dict, np.ndarray, np.ndarray]:
    """The row of one solved case and its 128^3 speed and vector fields."""
    prov = json.loads((case / "provenance.json").read_text())
    with np.load(case / "voxels.npz") as z:
        v, vec = z["speed_128"].astype(np.float64), z["vector_128"].astype(np.float64)
    row = {"model": name, "case": str(case), **{k: prov.get(k) for k in PROVENANCE_KEYS}}
    row["cfd_saving_pct_128"] = round(saving_at_128(case, speed, angle), 3)
    return row, v, vec


def compare_cases(reference: tuple[str, Path], variant: tuple[str, Path], speed: float, angle: float) -> list[dict]:
    """Rows of one condition solved two ways: ``(name, --cases folder)`` each, the variant's row
    with its drag change and its mean and largest |v - v_reference| / U over the water voxels of
    the 128^3 grid (columns ``*_minus_<reference name>``)."""
    cases = [(m, Path(root) / "medium" / condition_name(speed, angle)) for m, root in (reference, variant)]
    for _, c in cases:
        if not (c / "voxels.npz").is_file():
            raise FileNotFoundError(f"{c}/voxels.npz: the condition is not solved there")
    (r_ref, v_ref, vec_ref), (r_var, v_var, vec_var) = (model_row(m, c, speed, angle) for m, c in cases)
    grid, hull, gap = Grid(128), HullGeometry(), calibrated_propeller().gap_m
    for row, v, vec in ((r_ref, v_ref, vec_ref), (r_var, v_var, vec_var)):
        w = wake_numbers(v_ref, v, vec, speed, angle, grid, hull, gap)
        row.update({k.replace("v2_", ""): val for k, val in w.items() if k.startswith("v2_")})
    tag = _TAGS.get(reference[0], reference[0])
    d = np.abs(v_var - v_ref)[(v_ref > 0) & (v_var > 0)] / speed  # every water voxel of the 128^3 grid
    r_ref[f"mean_abs_minus_{tag}"], r_ref[f"max_abs_minus_{tag}"] = 0.0, 0.0
    r_var[f"mean_abs_minus_{tag}"], r_var[f"max_abs_minus_{tag}"] = float(f"{d.mean():.3g}"), float(f"{d.max():.3g}")
    r_var["drag_change_pct"] = round(100 * (r_var["drag_n"] / r_ref["drag_n"] - 1), 2)
    r_ref["drag_change_pct"] = 0.0
    return [{"speed_m_s": speed, "angle_deg": angle, **r} for r in (r_ref, r_var)]


_TAGS = {"kOmegaSST": "sst"}  # the published CSV's column names


def compare(sst: Path, rke: Path, speed: float, angle: float) -> list[dict]:
    return compare_cases(("kOmegaSST", sst), ("realizableKE", rke), speed, angle)


def write_case_rows(rows: list[dict], out: Path) -> None:
    """The rows of :func:`compare_cases` as CSV at ``out``, and one printed line each (the case
    folder left out of the line)."""
    from evaluation.report.table import write_rows_csv

    write_rows_csv(rows, out)
    for r in rows:
        print(", ".join(f"{k} {v}" for k, v in r.items() if k != "case"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.turbulence_model", description=__doc__.split("\n\n")[0])
    ap.add_argument("--sst", default="outputs/gci/background32", help="--cases folder of the kOmegaSST solve")
    ap.add_argument("--rke", default="outputs/rans_rke", help="--cases folder of the realizableKE solve")
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--angles", default="0,30", help="headings (deg), comma-separated")
    ap.add_argument("--out", default="docs/results/rans/rans_turbulence_model.csv")
    a = ap.parse_args(argv)

    def run() -> int:
        angles = [float(x) for x in a.angles.split(",") if x.strip()]
        rows = [r for ang in angles for r in compare(Path(a.sst), Path(a.rke), a.speed, ang)]
        write_case_rows(rows, Path(a.out))
        print(f"wrote {a.out} (axis |v|/U at {', '.join(f'{b:g}' for b in BEHIND_M)} m behind the transom)")
        return 0

    return run_cli(run, "python -m studies.turbulence_model")


if __name__ == "__main__":
    sys.exit(main())
