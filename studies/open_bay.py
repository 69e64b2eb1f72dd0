"""Whether the dataset opens the payload bay: two conditions solved with the bay cut into the hull
(time-averaged once the forces vary < 1 % over 100 iterations) beside the dataset's closed-bay
solves, and the change in the cfd-vs-current saving at 128^3 against its grid uncertainty.

    python -m surrogates.data rans --bay-open --speeds 2:2:1 --angles 0:30:30 \\
        --cases outputs/rans_bay --out outputs/rans_bay_128.h5
    python -m studies.open_bay [--closed outputs/rans_cases_v2] [--open outputs/rans_bay]
        [--gci docs/results/rans/rans_gci.csv] [--out docs/results/rans/rans_open_bay.csv]

The rule (the issue's): keep the bay open in the dataset if the saving changes by more than the
GCI of the saving on the dataset's mesh at either heading, closed otherwise. One row per heading
and bay, with the drag, the wake numbers, the saving, |v_open - v_closed| / U over the 128^3
water voxels, how the open solve was averaged, and the verdict.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from studies.turbulence_model import compare_cases, write_case_rows
from surrogates.cli import run_cli
from surrogates.data.rans.conditions import condition_name

AVERAGING_KEYS = ("bay_open", "convergence", "averaged_iterations", "mean_force_variation")


def saving_gci(path: Path, speed: float, angle: float) -> float:
    """The GCI (%) of the cfd-vs-current saving at 128^3 on the dataset's mesh (rans_gci.csv)."""
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if (
                r["quantity"] == "cfd_saving_pct_128"
                and abs(float(r["speed_m_s"]) - speed) < 1e-6
                and abs(float(r["angle_deg"]) - angle) < 1e-6
            ):
                return float(r["gci_dataset_pct"])
    raise ValueError(f"{path}: no cfd_saving_pct_128 row at {speed:g} m/s, {angle:g} deg; run studies.gci there")


def bay_rows(closed: Path, open_: Path, gci: Path, speed: float, angles: list[float]) -> list[dict]:
    """The rows of every heading, each with ``saving_change_pct`` (relative to the closed bay),
    ``gci_saving_pct`` and ``beyond_gci``; the last column ``keep_open`` is the verdict over all."""
    rows = []
    for angle in angles:
        pair = compare_cases(("closed", closed), ("open", open_), speed, angle)
        g = saving_gci(gci, speed, angle)
        ref = pair[0]["cfd_saving_pct_128"]
        for root, row in zip((closed, open_), pair):
            prov = json.loads((Path(root) / "medium" / condition_name(speed, angle) / "provenance.json").read_text())
            row.update({k: prov.get(k) for k in AVERAGING_KEYS})
            change = 100 * (row["cfd_saving_pct_128"] / ref - 1) if ref else float("nan")
            row.update(saving_change_pct=round(change, 2), gci_saving_pct=g, beyond_gci=abs(change) > g)
        rows += pair
    keep = any(r["beyond_gci"] for r in rows if r["model"] == "open")
    return [{**r, "keep_open": keep} for r in rows]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.open_bay", description=__doc__.split("\n\n")[0])
    ap.add_argument("--closed", default="outputs/rans_cases_v2", help="--cases folder of the dataset's solves")
    ap.add_argument("--open", default="outputs/rans_bay", help="--cases folder of the --bay-open solves")
    ap.add_argument("--gci", default="docs/results/rans/rans_gci.csv")
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--angles", default="0,30", help="headings (deg), comma-separated")
    ap.add_argument("--out", default="docs/results/rans/rans_open_bay.csv")
    a = ap.parse_args(argv)

    def run() -> int:
        angles = [float(x) for x in a.angles.split(",") if x.strip()]
        rows = bay_rows(Path(a.closed), Path(a.open), Path(a.gci), a.speed, angles)
        write_case_rows(rows, Path(a.out))
        verdict = "open" if rows[0]["keep_open"] else "closed"
        print(f"wrote {a.out}; the dataset keeps the bay {verdict} (saving change against its GCI)")
        return 0

    return run_cli(run, "python -m studies.open_bay")


if __name__ == "__main__":
    sys.exit(main())
