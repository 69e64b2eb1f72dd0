"""The dataset file of a RANS build: the converged conditions' voxels, and the provenance the file
keeps of each (the conditions left out are listed, never written)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..dataset import DatasetHeader, write_dataset
from ..geometry import Grid, HullGeometry, goal_voxel, voxelise_hull
from .build import read_records
from .case import NU_WATER, RHO_WATER, CaseSettings, recorded_settings
from .conditions import BAY_NOTE, condition_name, source_tag
from .records import case_identity, check_voxels, reuse_problem


def usable_conditions(root: Path, pairs, identity_of, resolution: int) -> tuple[list, dict, list[str]]:
    """The conditions of ``pairs`` whose case folder under ``root`` can be written at
    ``resolution``: (good pairs, their records, one line per condition left out and why);
    ``identity_of(speed)`` is the case identity asked for at that speed."""
    recs = read_records(root, pairs)
    good, left_out = [], []
    for s, a in pairs:
        p = recs.get((s, a))
        where = f"U={s:g} m/s, angle={a:g} deg"
        if p is None:
            left_out.append(f"{where}: not solved yet")
            continue
        if isinstance(p, str):
            left_out.append(f"{where}: {p}")
            continue
        problem = reuse_problem(p, s, a, identity_of(s))
        if problem is not None:
            left_out.append(f"{where}: {problem}; rerun the build (without --collect) to solve it again")
        elif not p["converged"]:
            left_out.append(f"{where}: {p['failure']}")
        else:
            bad = check_voxels(root / condition_name(s, a) / "voxels.npz", s, [resolution])
            if bad is None:
                good.append((s, a))
            elif "no field at" in bad:
                left_out.append(
                    f"{where}: {bad}; rerun the build without --collect and with --sample "
                    f"including {resolution} (sampled from the kept solution, no solve)"
                )
            else:
                left_out.append(f"{where}: {bad}")
    return good, recs, left_out


def write_rans_dataset(
    out: Path,
    cases: Path,
    pairs,
    settings: CaseSettings,
    resolution: int,
    *,
    dtype: str = "float16",
    vectors: bool = True,
    hull: HullGeometry = HullGeometry(),
    solver: str | None = None,
) -> tuple[Path, list[str]]:
    """The dataset file of the converged conditions of ``pairs`` at ``resolution`` solved with
    ``settings`` (and ``solver``, e.g. ``OpenFOAM v1912 simpleFoam kOmegaSST``; default: the one
    the first record names); returns it and one line per condition left out (not solved, not
    converged, failed, solved with other settings, corrupt)."""
    root = Path(cases) / settings.mesh
    if solver is None:
        first = next((r for r in read_records(root, pairs).values() if isinstance(r, dict)), None)
        solver = first["identity"].get("solver", first.get("solver")) if first else "unknown"
    good, provs, left_out = usable_conditions(
        root, pairs, lambda s: case_identity(settings, solver, hull, s), resolution
    )
    if not good:
        raise ValueError(
            f"{root}: no converged condition to write at {resolution}^3 ({len(left_out)} left out"
            + (f"; first: {left_out[0]}" if left_out else "")
            + ")"
        )
    key = f"speed_{int(resolution)}"
    grid = Grid(int(resolution))
    solid = voxelise_hull(grid, hull)
    version = solver.split()[1]
    tag = source_tag(version, settings.propeller, settings.layers, settings.turbulence, settings.bay_open)
    meta_conditions = [_compact(provs[p], resolution, provs.get((p[0], 0.0))) for p in good]
    header = DatasetHeader(
        resolution=grid.resolution,
        solid=solid,
        goal_index=goal_voxel(grid, solid, hull),
        domain_m=tuple(grid.domain_m),
        origin_m=tuple(grid.origin_m),
        source=tag,
        metadata={
            "generator": tag,
            "solver": solver,
            "case": asdict(settings),
            "hull": asdict(hull),
            "bay": BAY_NOTE,
            "nu_m2_s": NU_WATER,
            "rho_kg_m3": RHO_WATER,
            "conditions": meta_conditions,
            "left_out": left_out,
        },
    )

    def samples():
        for i, (s, a) in enumerate(good):
            with np.load(root / condition_name(s, a) / "voxels.npz") as z:
                v = z[key]
                yield (i, s, a, (v, z[f"vector_{resolution}"]) if vectors else v)

    path = write_dataset(out, header, samples(), len(good), dtype=dtype, vectors=vectors)
    return path, left_out


def conditions_done(paths, settings: CaseSettings) -> set:
    """Keys (``condition_key``) of the conditions already in the dataset files ``paths`` (a build's
    earlier parts, made with ``--collect``) built with ``settings``; a file of another case is
    refused naming its first differing field."""
    from ..dataset import DatasetError, load_dataset
    from ..ranges import condition_key
    from .records import mismatch

    want = asdict(settings)
    done = set()
    for path in paths:
        ds = load_dataset(path)
        got = ds.metadata.get("case")
        got = recorded_settings(got) if isinstance(got, dict) else got
        if got != want:
            diff = mismatch(got, want) if isinstance(got, dict) else f"got {got!r}"
            raise DatasetError(
                f"{path}: metadata.case differs from this build's ({diff}); --skip-done takes "
                "parts of the same case only"
            )
        done |= {condition_key(float(s), float(a)) for s, a in zip(ds.speed, ds.angle)}
    return done


def _compact(p: dict, resolution: int, zero: dict | None = None) -> dict:
    """The per-condition provenance kept in the dataset file (HDF5 attributes stay small);
    ``zero`` is the 0-deg record at the same speed (its drag is ``drag0_n`` when the case had none)."""
    keys = (
        "speed",
        "angle",
        "mesh",
        "cells",
        "iterations",
        "residuals",
        "converged",
        "convergence",
        "cd",
        "cl",
        "drag_n",
        "drag0_n",
        "thrust_n",
        "thrust_deduction",
        "torque_nm",
        "swirl",
        "bay_open",
        "layers",
        "yplus_mean",
        "yplus_in_band",
        "wall_s",
        "restart_from_speed",
    )
    out = {k: p.get(k) for k in keys}
    # an unsteady condition's answer is a time average: over which iterations, and how settled
    out.update({k: p[k] for k in ("averaged_from", "averaged_iterations", "mean_force_variation") if k in p})
    if out["thrust_n"] is not None and out["drag0_n"] is None and isinstance(zero, dict) and zero.get("converged"):
        out["drag0_n"] = zero.get("drag_n")
    out["filled_voxels"] = (p.get("filled_voxels") or {}).get(str(resolution))
    return out
