"""The dataset file of a RANS build: the converged conditions' voxels, and the provenance the file
keeps of each (the conditions left out are listed, never written)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..dataset import DatasetHeader, write_dataset
from ..geometry import Grid, HullGeometry, goal_voxel, voxelise_hull
from .build import BAY_NOTE, condition_name, read_provenance, source_tag
from .case import CaseSettings


def write_rans_dataset(out: Path, cases: Path, pairs, settings: CaseSettings, resolution: int, *,
                       dtype: str = "float16", vectors: bool = True, hull: HullGeometry = HullGeometry()) -> tuple[Path, list[str]]:
    """The dataset file of the converged conditions of ``pairs`` at ``resolution``; returns it and
    one line per condition left out (not solved, not converged, failed)."""
    root = Path(cases) / settings.mesh
    provs = read_provenance(root, pairs)
    good, left_out = [], []
    for s, a in pairs:
        p = provs.get((s, a))
        if p is None:
            left_out.append(f"U={s:g} m/s, angle={a:g} deg: not solved yet")
        elif not p.get("converged"):
            left_out.append(f"U={s:g} m/s, angle={a:g} deg: {p.get('failure', 'not converged')}")
        elif not (root / condition_name(s, a) / "voxels.npz").exists():
            left_out.append(f"U={s:g} m/s, angle={a:g} deg: voxels.npz missing")
        else:
            good.append((s, a))
    if not good:
        raise ValueError(f"{root}: no converged condition to write ({len(left_out)} left out)")
    key = f"speed_{int(resolution)}"
    with np.load(root / condition_name(*good[0]) / "voxels.npz") as z:
        if key not in z:
            raise ValueError(f"{root / condition_name(*good[0]) / 'voxels.npz'}: no field at {resolution}^3 "
                             f"(sampled at {sorted(k[6:] for k in z if k.startswith('speed_'))}); rerun with --sample {resolution}")
    grid = Grid(int(resolution))
    solid = voxelise_hull(grid, hull)
    version = provs[good[0]]["solver"].split()[1]
    meta_conditions = [_compact(provs[p], resolution) for p in good]
    header = DatasetHeader(
        resolution=grid.resolution, solid=solid, goal_index=goal_voxel(grid, solid, hull),
        domain_m=tuple(grid.domain_m), origin_m=tuple(grid.origin_m), source=source_tag(version),
        metadata={"generator": source_tag(version), "solver": provs[good[0]]["solver"], "case": asdict(settings), "hull": asdict(hull), "bay": BAY_NOTE,
                  "nu_m2_s": 1e-6, "conditions": meta_conditions, "left_out": left_out},
    )

    def samples():
        for i, (s, a) in enumerate(good):
            with np.load(root / condition_name(s, a) / "voxels.npz") as z:
                v = z[key]
                yield (i, s, a, (v, z[f"vector_{resolution}"]) if vectors else v)

    path = write_dataset(out, header, samples(), len(good), dtype=dtype, vectors=vectors)
    return path, left_out


def _compact(p: dict, resolution: int) -> dict:
    """The per-condition provenance kept in the dataset file (HDF5 attributes stay small)."""
    keys = ("speed", "angle", "cells", "iterations", "residuals", "converged", "cd", "cl", "wall_s", "restart_from_speed")
    out = {k: p.get(k) for k in keys}
    out["filled_voxels"] = (p.get("filled_voxels") or {}).get(str(resolution))
    return out
