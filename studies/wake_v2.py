"""The propelled wake against the bare hull's: what the disk, the swirl and the layers changed.

    python -m studies.wake_v2 [--v1 datasets/rans_v1/rans_128.h5] [--cases outputs/rans_cases_v2]
        [--speed 3] [--angles 0,30] [--figure docs/figures/rans_v1_v2_wake.png]
        [--out docs/results/rans/rans_v2_wake.csv]

For each heading: the v1 truth (no propeller, no layers) from its dataset file and the v2 case
(`python -m surrogates.data rans`, the propelled, layered case) from its solved case folder
(``voxels.npz``: speed and velocity vector on the 128^3 planning grid, the same voxels). Reads,
per heading, on the hull axis behind the transom, the speed |v| / U at 2, 5, 10 and 20 m; the
lowest |v| / U within 3 m of the axis across the wake 5 m behind the disk (the deficit ring);
the largest azimuthal speed about the axis there (the swirl, v2 only: v1 holds no vectors);
the v2 - v1 difference of the whole field (mean |d| / U over water voxels within 15 m of the
wake axis). Writes the table and a figure of |v| / U in the horizontal plane through the axis,
v1 against v2, one column per heading.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from surrogates.cli import run_cli
from surrogates.data.geometry import Grid, HullGeometry
from surrogates.data.rans.conditions import condition_name

BEHIND_M = (2.0, 5.0, 10.0, 20.0)


def _v1_speed(path: Path, speed: float, angle: float) -> np.ndarray:
    import h5py

    with h5py.File(path, "r") as f:
        sp, an = f["speed"][:], f["angle"][:]
        hit = np.flatnonzero(np.isclose(sp, speed, atol=1e-3) & np.isclose(an, angle, atol=1e-3))
        if not len(hit):
            raise ValueError(f"{path}: no condition at {speed:g} m/s, {angle:g} deg")
        return np.asarray(f["velocity"][int(hit[0])], dtype=np.float32)


def _v2_fields(cases: Path, speed: float, angle: float, res: int) -> tuple[np.ndarray, np.ndarray]:
    case = Path(cases) / "medium" / condition_name(speed, angle)
    try:
        d = np.load(case / "voxels.npz")
    except FileNotFoundError:
        raise FileNotFoundError(f"{case}/voxels.npz: the condition is not solved yet in {cases}") from None
    return d[f"speed_{res}"], d[f"vector_{res}"]


def _index(grid: Grid, x: float, y: float, z: float) -> tuple[int, int, int]:
    return tuple(
        int(np.clip(math.floor((c - o) / grid.voxel_m), 0, grid.resolution - 1))
        for c, o in zip((x, y, z), grid.origin_m)
    )


def wake_numbers(
    v1: np.ndarray,
    v2: np.ndarray,
    vec2: np.ndarray,
    speed: float,
    angle: float,
    grid: Grid,
    hull: HullGeometry,
    gap_m: float,
) -> dict:
    """The table row of one heading (see the module); lengths in m along the inflow from the
    transom's centre, speeds as fractions of U."""
    d = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle)), 0.0])
    stern = np.array([hull.stern_x, 0.0, 0.0])
    row = {"speed_m_s": speed, "angle_deg": angle}
    for b in BEHIND_M:
        i = _index(grid, *(stern + b * d))
        row[f"v1_axis_{b:g}m"] = round(float(v1[i]) / speed, 3)
        row[f"v2_axis_{b:g}m"] = round(float(v2[i]) / speed, 3)
    # the cross-section 5 m behind the disk: voxels within 3 m of the wake axis, within half a voxel of the plane
    centre = stern + (gap_m + 5.0) * d
    pts = np.stack(np.meshgrid(*(grid.centres(a) for a in range(3)), indexing="ij"), -1)
    rel = pts - centre
    along = rel @ d
    radial = rel - along[..., None] * d
    r = np.linalg.norm(radial, axis=-1)
    near = (np.abs(along) <= 0.5 * grid.voxel_m) & (r <= 3.0) & (v2 > 0)
    row["v1_min_5m_behind_disk"] = round(float(v1[near].min()) / speed, 3)
    row["v2_min_5m_behind_disk"] = round(float(v2[near].min()) / speed, 3)
    row["v2_max_5m_behind_disk"] = round(float(v2[near].max()) / speed, 3)
    # azimuthal speed about the wake axis: (d x radial_unit) . v
    vel = np.moveaxis(vec2, 0, -1)[near]
    ru = radial[near] / np.maximum(r[near], 1e-9)[:, None]
    tang = np.cross(d, ru)
    row["v2_max_swirl_5m_behind_disk"] = round(float(np.abs((vel * tang).sum(-1)).max()) / speed, 3)
    wake = (v1 > 0) & (v2 > 0) & (np.linalg.norm(radial, axis=-1) <= 15.0) & (along > -hull.length)
    row["mean_abs_v2_minus_v1_in_wake"] = round(float(np.abs(v2[wake] - v1[wake]).mean()) / speed, 4)
    return row


def _figure(pairs, speed: float, grid: Grid, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = grid.resolution // 2 - 1  # the voxel layer through the axis (z ~ 0)
    x, y = grid.centres(0), grid.centres(1)
    fig, axes = plt.subplots(2, len(pairs), figsize=(5 * len(pairs), 7.5), squeeze=False, layout="constrained")
    for j, (angle, v1, v2) in enumerate(pairs):
        for i, (name, f) in enumerate((("v1: bare hull, no layers", v1), ("v2: disk + swirl, layers", v2))):
            ax = axes[i, j]
            im = ax.pcolormesh(x, y, (f[:, :, k] / speed).T, vmin=0.85, vmax=1.1, cmap="RdBu_r", shading="nearest")
            ax.set_xlim(-20, 50)
            ax.set_ylim(-20, 35)
            ax.set_aspect("equal")
            ax.set_title(f"{name}, {speed:g} m/s, {angle:g} deg", fontsize=9)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
    fig.colorbar(im, ax=axes, shrink=0.6, label="|v| / U (128^3 voxels, plane z = 0)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.wake_v2", description=__doc__.split("\n\n")[0])
    ap.add_argument("--v1", default="datasets/rans_v1/rans_128.h5")
    ap.add_argument("--cases", default="outputs/rans_cases_v2")
    ap.add_argument("--speed", type=float, default=3.0)
    ap.add_argument("--angles", default="0,30")
    ap.add_argument("--figure", default="docs/figures/rans_v1_v2_wake.png")
    ap.add_argument("--out", default="docs/results/rans/rans_v2_wake.csv")
    a = ap.parse_args(argv)
    return run_cli(lambda: _run(a), "python -m studies.wake_v2")


def _run(a) -> int:
    from surrogates.data.rans.propulsion import calibrated_propeller

    grid, hull, gap = Grid(128), HullGeometry(), calibrated_propeller().gap_m
    rows, pairs = [], []
    for angle in (float(x) for x in a.angles.split(",")):
        v1 = _v1_speed(Path(a.v1), a.speed, angle)
        v2, vec2 = _v2_fields(Path(a.cases), a.speed, angle, 128)
        rows.append(wake_numbers(v1, v2, vec2, a.speed, angle, grid, hull, gap))
        pairs.append((angle, v1, v2))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    with open(a.out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _figure(pairs, a.speed, grid, Path(a.figure))
    for r in rows:
        print(r)
    print(f"wrote {a.out} and {a.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
