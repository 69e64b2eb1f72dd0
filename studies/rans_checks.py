"""How physical are the OpenFOAM RANS fields, and how far are the synthetic wakes from them?

    python -m studies.rans_checks --rans data/rans_128.h5 --cases outputs/rans_cases \\
        [--out docs/results/rans/rans_checks.json]

Prints, with the reference each check is held against (docs/rans.md):
* drag: the hull's drag coefficient per speed at 0 deg against Hoerner's streamlined body of
  revolution with the ITTC-57 friction line at the same Reynolds number (plus a flat transom's
  base drag);
* far-wake decay: the centreline deficit at 0 deg against the axisymmetric similarity law
  u_d ~ (x - x0)^(-2/3);
* speed similarity: v / U at two speeds of one heading;
* synthetic against RANS, condition by condition: wake deficit, width and deflection two hull
  lengths behind the stern, and the cfd-vs-current energy saving, on the same grid.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from surrogates.data import load_dataset
from studies.drag_references import drag_table
from surrogates.data.geometry import Grid, HullGeometry


@dataclass
class WakeShape:
    """Two hull lengths behind the stern, on the voxels: the largest deficit 1 - v/U, the wake's
    equivalent radius sqrt(area / pi) of voxels above half that deficit (m), and the lateral
    position y of the deficit centre (m, + is leeward)."""

    deficit: float
    radius_m: float
    centre_y_m: float


def wake_shape(
    v: np.ndarray, solid: np.ndarray, speed: float, grid: Grid, hull: HullGeometry, lengths: float = 2.0
) -> WakeShape:
    x = hull.stern_x + lengths * hull.length
    i, _, _ = grid.index_of(np.array([x, 0.0, 0.0]))
    d = np.where(solid[i], 0.0, 1.0 - v[i] / speed)
    zc = grid.centres(2)
    d[:, np.abs(zc) > 10.0] = 0.0  # the wake leaves at hull depth; the domain's edges are not wake
    k = np.unravel_index(np.argmax(d), d.shape)
    peak = float(d[k])
    area = float((d >= 0.5 * peak).sum()) * grid.voxel_m**2 if peak > 0 else 0.0
    w = np.clip(d, 0, None)
    y = float((w.sum(1) * grid.centres(1)).sum() / max(w.sum(), 1e-12))
    return WakeShape(peak, math.sqrt(area / math.pi), y)


def centreline_decay(v: np.ndarray, solid: np.ndarray, speed: float, grid: Grid, hull: HullGeometry) -> dict:
    """Peak deficit per x-plane behind the stern at 0 deg, and the exponent of a power-law fit
    over 0.5-3 hull lengths (the similarity law: -2/3)."""
    xs = grid.centres(0)
    rows = []
    for i, x in enumerate(xs):
        if x <= hull.stern_x + 0.5 * hull.length:
            continue
        d = np.where(solid[i], 0.0, 1.0 - v[i] / speed)
        d[:, np.abs(grid.centres(2)) > 10.0] = 0.0
        d[np.abs(grid.centres(1)) > 10.0, :] = 0.0
        rows.append((float(x - hull.stern_x), float(d.max())))
    r = np.array(rows)
    ok = r[:, 1] > 0
    slope = float(np.polyfit(np.log(r[ok, 0]), np.log(r[ok, 1]), 1)[0]) if ok.sum() > 2 else float("nan")
    return {"distance_m": r[:, 0].tolist(), "deficit": r[:, 1].tolist(), "exponent": slope, "reference": -2 / 3}


def cells_from_solution(cases: Path, mesh: str, speed: float, angle: float):
    """The cells of a solved condition rebuilt from its heading's mesh and its kept solution
    (the build keeps both): (CellField, work folder)."""
    import shutil
    import tempfile

    from surrogates.data.rans.conditions import condition_name
    from surrogates.data.rans.solver import read_cells

    from surrogates.data.rans.case import layer_band
    from surrogates.data.rans.conditions import mesh_name

    root = Path(cases) / mesh
    sol = root / condition_name(speed, angle) / "solution"
    # the layered case meshes each heading once per layer band (mesh_A<heading>_<band>); the
    # bare hull's one mesh per heading has no band in its name
    meshes = [root / mesh_name(angle, layer_band(speed).name), root / mesh_name(angle), root / f"mesh_A{angle:.2f}"]
    mesh_case = next((m for m in meshes if (m / "system").is_dir()), None)
    if mesh_case is None:
        raise FileNotFoundError(f"{meshes[0]} (or {meshes[1].name}): the heading's mesh is not under --cases")
    work = Path(tempfile.mkdtemp(prefix="rans_cells_"))
    shutil.copytree(mesh_case / "system", work / "system")
    shutil.copytree(mesh_case / "constant", work / "constant")
    shutil.copytree(sol, work / "1")
    try:
        return read_cells(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def centreline_from_cells(cells, speed: float, hull: HullGeometry = HullGeometry()) -> dict:
    """Centreline deficit 1 - |U|/U behind the stern at 0 deg from the cells that hold the axis,
    per 1 m of x; the power-law exponent over 1-3 hull lengths (origin at the stern) and between
    stations (the axisymmetric similarity law: -2/3)."""
    e = np.cbrt(cells.volumes)
    c = cells.centres
    on_axis = (np.abs(c[:, 1]) <= 0.5 * e + 1e-9) & (np.abs(c[:, 2]) <= 0.5 * e + 1e-9) & (c[:, 0] > hull.stern_x)
    x = c[on_axis, 0] - hull.stern_x
    d = 1.0 - np.linalg.norm(cells.velocity[on_axis], axis=1) / speed
    bins = np.floor(x).astype(int)
    xs, ds = [], []
    for b in np.unique(bins):
        xs.append(float(x[bins == b].mean()))
        ds.append(float(d[bins == b].mean()))
    xs, ds = np.array(xs), np.array(ds)
    far = (xs >= hull.length) & (xs <= 3 * hull.length) & (ds > 0)
    fixed = float(np.polyfit(np.log(xs[far]), np.log(ds[far]), 1)[0])
    at = {k: float(np.interp(k * hull.length, xs, ds)) for k in (1, 2, 3)}
    # the local exponent between stations: it tends to the similarity law's as the wake develops
    local = {f"{k}-{k + 1}L": math.log(at[k + 1] / at[k]) / math.log((k + 1) / k) for k in (1, 2)}
    return {
        "deficit_at": {f"{k}L": v for k, v in at.items()},
        "exponent_1_to_3L": fixed,
        "local_exponent": local,
        "reference": -2 / 3,
    }


def cfd_saving(
    v: np.ndarray, solid: np.ndarray, goal, speed: float, angle: float, voxel_m: float, n_starts: int = 36
) -> float:
    """The cfd-vs-current energy saving (%) of one condition, as the benchmark computes it."""
    from planning import condition_starts, current_field, path_metrics, plan

    starts = condition_starts(solid, speed, angle, n_starts, 0)
    e = {}
    for name, f in (("cfd", v), ("current", current_field(v, solid))):
        res = plan(f, solid, goal, starts, voxel_m)
        e[name] = sum(path_metrics(p, v, solid, voxel_m, speed).energy_j for p in res.paths)
    return 100.0 * (e["current"] - e["cfd"]) / e["current"]


def mesh_independence(
    cases: Path, speed: float, angle: float, resolutions=(64, 128), meshes=("coarse", "medium", "fine")
) -> dict:
    """One condition solved on several mesh levels: the wake-region difference of v / U against
    the finest mesh solved, and the cfd-vs-current saving on each, per planning grid."""
    from surrogates.data.geometry import goal_voxel, voxelise_hull
    from surrogates.data.rans.conditions import condition_name

    found = {m: Path(cases) / m / condition_name(speed, angle) / "voxels.npz" for m in meshes}
    found = {m: p for m, p in found.items() if p.exists()}
    out = {"speed": speed, "angle": angle, "meshes": list(found), "grids": {}}
    if len(found) < 2:
        return out
    ref = list(found)[-1]
    for R in resolutions:
        grid = Grid(R)
        solid = voxelise_hull(grid)
        goal = goal_voxel(grid, solid)
        fields = {}
        for m, p in found.items():
            with np.load(p) as z:
                if f"speed_{R}" in z:
                    fields[m] = z[f"speed_{R}"].astype(np.float64)
        if ref not in fields:
            continue
        wake = (~solid) & (fields[ref] < 0.99 * speed)
        row = {}
        for m, v in fields.items():
            row[m] = {
                "cfd_saving_pct": cfd_saving(v, solid, goal, speed, angle, grid.voxel_m),
                "wake_mean_abs_diff_over_U": float(np.abs(v - fields[ref])[wake].mean() / speed) if m != ref else 0.0,
                "wake_max_abs_diff_over_U": float(np.abs(v - fields[ref])[wake].max() / speed) if m != ref else 0.0,
            }
        out["grids"][str(R)] = {"reference_mesh": ref, "wake_voxels": int(wake.sum()), "by_mesh": row}
    return out


def speed_similarity(ds, angle: float, a: float, b: float) -> dict:
    ia, ib = ds.condition_index(a, angle), ds.condition_index(b, angle)
    fluid = ~ds.solid
    va, vb = ds.velocity[ia][fluid] / a, ds.velocity[ib][fluid] / b
    diff = np.abs(va - vb)
    wake = (va < 0.99) | (vb < 0.99)
    return {
        "angle": angle,
        "speeds": [a, b],
        "max_abs_diff_over_U": float(diff.max()),
        "mean_abs_diff_over_U_in_wake": float(diff[wake].mean()) if wake.any() else float("nan"),
        "wake_voxels": int(wake.sum()),
    }


def compare_synthetic(ds, limit: int | None = None) -> list[dict]:
    """Each RANS condition against the synthetic wake of the same (U, theta) on the same grid."""
    from surrogates.data.sampling import synthesize_many

    hull = HullGeometry()
    grid = Grid(ds.resolution)
    idx = list(range(ds.n_conditions))[:limit]
    synth = {i: f.velocity for i, f in synthesize_many(ds.speed[idx], ds.angle[idx], ds.resolution, hull=hull)}
    rows = []
    for n, i in enumerate(idx):
        s, a = float(ds.speed[i]), float(ds.angle[i])
        out = {"speed": s, "angle": a}
        for tag, v, solid in (("rans", ds.velocity[i], ds.solid), ("synthetic", synth[n], ds.solid)):
            w = wake_shape(v, solid, s, grid, hull)
            out[tag] = {**asdict(w), "cfd_saving_pct": cfd_saving(v, solid, ds.goal_index, s, a, ds.voxel_m)}
        rows.append(out)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.rans_checks", description=__doc__.splitlines()[0])
    ap.add_argument("--rans", required=True, help="a RANS dataset file (python -m surrogates.data rans)")
    ap.add_argument("--out", default=None, help="JSON file for every figure")
    ap.add_argument(
        "--cases", default=None, help="the build's --cases folder: the centreline from the cells themselves"
    )
    ap.add_argument("--mesh-check", default=None, help="SPEED,ANGLE: compare the mesh levels solved for that condition")
    ap.add_argument(
        "--limit", type=int, default=None, help="compare only the first N conditions with the synthetic wakes"
    )
    a = ap.parse_args(argv)
    ds = load_dataset(a.rans)
    hull, grid = HullGeometry(), Grid(ds.resolution)
    prov = ds.metadata.get("conditions", [])
    out = {"dataset": str(a.rans), "source": ds.source, "resolution": ds.resolution}
    out["drag"] = drag_table(prov, hull)
    print(f"drag at 0 deg ({ds.source}; Cd on the {5.51:.2f} m^2 section, along the inflow):")
    for r in out["drag"]:
        print(
            f"  U {r['speed']:.1f} m/s Re {r['reynolds']:.2e}: Cd {r['cd']:.4f}; Hoerner body {r['hoerner_body']:.4f}, "
            f"+ transom {r['hoerner_with_transom']:.4f} (ratio {r['ratio']:.2f}); ITTC-57 "
            f"friction alone {r['friction_ittc']:.4f}"
        )
    zero = [i for i in range(ds.n_conditions) if abs(ds.angle[i]) < 1e-6]
    if zero and a.cases:
        i = min(zero, key=lambda j: abs(ds.speed[j] - 2.0))
        cells = cells_from_solution(
            Path(a.cases), ds.metadata.get("case", {}).get("mesh", "medium"), float(ds.speed[i]), 0.0
        )
        out["decay_cells"] = {"speed": float(ds.speed[i]), **centreline_from_cells(cells, float(ds.speed[i]), hull)}
        dc = out["decay_cells"]
        print(
            f"centreline deficit from the cells at 0 deg, U {dc['speed']:.1f} m/s: "
            + ", ".join(f"{100 * v:.1f} % at {k}" for k, v in dc["deficit_at"].items())
            + f"; exponent over 1-3 L {dc['exponent_1_to_3L']:.2f}, locally "
            + ", ".join(f"{v:.2f} ({k})" for k, v in dc["local_exponent"].items())
            + "; similarity law -0.67"
        )
    if zero:
        i = min(zero, key=lambda j: abs(ds.speed[j] - 2.0))
        out["decay"] = {
            "speed": float(ds.speed[i]),
            **centreline_decay(ds.velocity[i], ds.solid, float(ds.speed[i]), grid, hull),
        }
        print(
            f"far-wake centreline deficit at 0 deg, U {ds.speed[i]:.1f} m/s, {ds.resolution}^3: power-law exponent "
            f"{out['decay']['exponent']:.2f} over 0.5-3 L (similarity law -0.67)"
        )
    angles = sorted(set(float(x) for x in ds.angle))
    out["speed_similarity"] = []
    for ang in (angles[0], angles[-1]):
        sp = sorted(float(s) for s, x in zip(ds.speed, ds.angle) if abs(x - ang) < 1e-6)
        if len(sp) >= 2:
            r = speed_similarity(ds, ang, sp[0] if sp[0] >= 1.0 else sp[1], sp[-1])
            out["speed_similarity"].append(r)
            print(
                f"speed similarity at {ang:g} deg, U {r['speeds'][0]:g} vs {r['speeds'][1]:g} "
                f"m/s: max |dv|/U {r['max_abs_diff_over_U']:.4f}, "
                f"mean in the wake {r['mean_abs_diff_over_U_in_wake']:.4f} over {r['wake_voxels']} voxels"
            )
    if a.cases and a.mesh_check:
        sp, ang = (float(v) for v in a.mesh_check.split(","))
        mi = out["mesh_independence"] = mesh_independence(Path(a.cases), sp, ang)
        for R, g in mi["grids"].items():
            print(
                f"mesh independence at U {sp:g} m/s, {ang:g} deg, {R}^3 ({g['wake_voxels']} wake "
                f"voxels of the {g['reference_mesh']} mesh): "
                + "; ".join(
                    f"{m}: cfd saving {r['cfd_saving_pct']:.2f} %, wake |dv|/U mean "
                    f"{r['wake_mean_abs_diff_over_U']:.4f} max {r['wake_max_abs_diff_over_U']:.3f}"
                    for m, r in g["by_mesh"].items()
                )
            )
    out["synthetic_vs_rans"] = compare_synthetic(ds, a.limit)
    print("synthetic wake against RANS, 2 L behind the stern (means over conditions by angle):")
    for ang in angles:
        rs = [r for r in out["synthetic_vs_rans"] if abs(r["angle"] - ang) < 1e-6]
        if not rs:
            continue
        m = {
            k: {t: float(np.mean([r[t][k] for r in rs])) for t in ("rans", "synthetic")}
            for k in ("deficit", "radius_m", "centre_y_m", "cfd_saving_pct")
        }
        print(
            f"  {ang:4.0f} deg: deficit {m['deficit']['rans']:.3f} / "
            f"{m['deficit']['synthetic']:.3f}, radius {m['radius_m']['rans']:.1f} / "
            f"{m['radius_m']['synthetic']:.1f} m, centre y {m['centre_y_m']['rans']:+.1f} / "
            f"{m['centre_y_m']['synthetic']:+.1f} m, "
            f"cfd saving {m['cfd_saving_pct']['rans']:.2f} / "
            f"{m['cfd_saving_pct']['synthetic']:.2f} % (RANS / synthetic)"
        )
    if a.out:
        from surrogates.atomic import atomic_write_text

        atomic_write_text(a.out, json.dumps(out, indent=1))
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
