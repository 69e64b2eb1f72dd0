"""``python -m surrogates.data rans``: one case folder per condition, resumable and shardable.

Layout under ``--cases DIR`` (one subfolder per mesh level)::

    <mesh>/mesh_A30.00/            blockMesh + snappyHexMesh of one heading; mesh.json once checkMesh passed
    <mesh>/U2.000_A30.00/          the solver case of one condition
        provenance.json            cells, iterations, residuals, converged, Cd, wall times, restart
        voxels.npz                 the averaged fields at every sampled resolution (converged only)
        solution/                  the final U p k omega nut (a neighbouring speed restarts from them)

A condition is done once ``provenance.json`` exists: a killed build resumes with the rest, and an
unconverged or failed condition is recorded there and left out of the dataset (retried with
``--retry-failed``); the dataset file is written by ``dataset.py``. Conditions run in rounds of one speed over every heading (:func:`schedule`);
each heading is meshed once, and each new speed starts from the nearest solved speed's fields
scaled by the speed ratio.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ...atomic import atomic_path, atomic_write_text
from ..geometry import Grid, HullGeometry, voxelise_hull
from ..ranges import condition_grid
from .case import CaseSettings, write_flow_case, write_mesh_case
from .sampling import average_cells
from .solver import (OpenFOAMError, check_mesh, latest_time, read_cells, require_openfoam, run_step,
                     solve_report)

SAMPLE_RESOLUTIONS = (64, 128)
SOLUTION_FIELDS = ("U", "p", "k", "omega", "nut")
BAY_NOTE = ("bay cavity closed in the flow solution (its flow is pseudo-steady and reaches no residual "
            "target); water voxels without cells take their neighbours' mean")


def source_tag(version: str) -> str:
    return f"openfoam-{version.split('-')[0]}-simpleFoam-kOmegaSST"


def condition_name(speed: float, angle: float) -> str:
    return f"U{speed:.3f}_A{angle:.2f}"


def parse_shard(text: str | None) -> tuple[int, int]:
    """``i/n`` (0 <= i < n) -> (i, n); None -> (0, 1)."""
    if text is None:
        return 0, 1
    try:
        i, n = (int(v) for v in str(text).split("/"))
    except ValueError:
        raise ValueError(f"--shard: expected i/n with whole numbers, got {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"--shard: expected 0 <= i < n, got {text!r}")
    return i, n


def plan_conditions(speeds: str, angles: str, shard: str | None = None) -> list[tuple[float, float]]:
    """(speed, angle) pairs sorted by angle then speed; shard ``i/n`` takes the i-th contiguous
    block, so a shard holds whole headings where it can (one mesh each, neighbours to restart from)."""
    sp, an = condition_grid(speeds, angles)
    pairs = sorted({(float(s), float(a)) for s, a in zip(sp, an)}, key=lambda p: (p[1], p[0]))
    for s, a in pairs:
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"--speeds: expected finite speeds > 0 m/s, got {s}")
        if not (math.isfinite(a) and -90 < a < 90):
            raise ValueError(f"--angles: expected finite headings in (-90, 90) deg, got {a}")
    i, n = parse_shard(shard)
    lo, hi = (len(pairs) * i) // n, (len(pairs) * (i + 1)) // n
    return pairs[lo:hi]


def ensure_mesh(root: Path, angle: float, settings: CaseSettings) -> Path:
    """The meshed case of heading ``angle`` (built once; concurrent builders keep the first)."""
    final = root / f"mesh_A{angle:.2f}"
    if (final / "mesh.json").exists():
        return final
    tmp = root / f".{final.name}.{os.getpid()}-{time.monotonic_ns()}"
    try:
        write_mesh_case(tmp, angle, settings)
        t0 = time.perf_counter()
        run_step(tmp, "blockMesh")
        run_step(tmp, "snappyHexMesh", "-overwrite")
        info = check_mesh(tmp)
        info["mesh_s"] = round(time.perf_counter() - t0, 1)
        info["levels"] = asdict(settings_levels(settings))
        atomic_write_text(tmp / "mesh.json", json.dumps(info, indent=1))
        if final.exists():  # a half-built leftover of a killed run: mesh.json was never written
            shutil.rmtree(final)
        try:
            os.rename(tmp, final)
        except OSError:
            if not (final / "mesh.json").exists():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def settings_levels(settings: CaseSettings):
    from .case import MESHES

    return MESHES[settings.mesh]


def _nearest_solution(root: Path, speed: float, angle: float) -> tuple[Path, float] | None:
    """The kept solution of the closest solved speed of this heading, or None."""
    best = None
    for prov in root.glob(f"U*_A{angle:.2f}/provenance.json"):
        try:
            p = json.loads(prov.read_text())
        except (OSError, ValueError):
            continue
        sol = prov.parent / "solution"
        if p.get("converged") and (sol / "U").exists():
            d = abs(math.log(p["speed"] / speed))
            if best is None or d < best[0]:
                best = (d, sol, float(p["speed"]))
    return None if best is None else (best[1], best[2])


def _restart_fields(case: Path, solution: Path, ratio: float) -> None:
    """Initial fields of ``case`` from a solved speed's, scaled: U and omega by the speed ratio,
    p and k by its square, nut by it (a Reynolds-similar start; the boundaries keep the template's)."""
    from foamlib import FoamFieldFile

    powers = {"U": 1, "p": 2, "k": 2, "omega": 1, "nut": 1}
    for name, power in powers.items():
        values = np.asarray(FoamFieldFile(solution / name).internal_field, dtype=np.float64) * ratio**power
        FoamFieldFile(case / "0" / name).internal_field = values


def solve_condition(root: Path, mesh_case: Path, speed: float, angle: float, settings: CaseSettings,
                    version: str, resolutions=SAMPLE_RESOLUTIONS, keep_fields: bool = False,
                    hull: HullGeometry = HullGeometry(), timeout: float | None = None) -> dict:
    """Solve, check and sample one condition; writes and returns its provenance."""
    case = root / condition_name(speed, angle)
    if case.exists():
        shutil.rmtree(case)  # an earlier attempt that never wrote its provenance
    t0 = time.perf_counter()
    write_flow_case(case, mesh_case, speed, angle, settings, hull)
    restart = _nearest_solution(root, speed, angle)
    if restart is not None:
        _restart_fields(case, restart[0], speed / restart[1])
    mesh_info = json.loads((mesh_case / "mesh.json").read_text())
    prov = {"speed": speed, "angle": angle, "cells": mesh_info["cells"], "mesh": settings.mesh,
            "solver": f"OpenFOAM {version} simpleFoam kOmegaSST", "residual_target": settings.residual,
            "restart_from_speed": None if restart is None else restart[1], "converged": False}
    try:
        if settings.procs > 1:
            run_step(case, "decomposePar", "-force")
            solve_s = run_step(case, "simpleFoam", procs=settings.procs, timeout=timeout)
            run_step(case, "reconstructPar", "-latestTime")
        else:
            solve_s = run_step(case, "simpleFoam", timeout=timeout)
        rep = solve_report(case, settings.residual)
        prov.update(iterations=rep.iterations, residuals={k: float(f"{v:.4g}") for k, v in rep.residuals.items()},
                    cd=round(rep.cd, 5), cl=round(rep.cl, 5), solve_s=round(solve_s, 1))
        if not rep.converged:
            worst = max(rep.residuals, key=rep.residuals.get)
            raise OpenFOAMError(f"{case}: not converged in {rep.iterations} iterations "
                                f"({worst} residual {rep.residuals[worst]:.2e} > target {settings.residual:g})")
        t1 = time.perf_counter()
        cells = read_cells(case)
        umax = float(np.linalg.norm(cells.velocity, axis=1).max())
        if umax > 5.0 * speed:
            raise OpenFOAMError(f"{case}: diverged (max |U| {umax:.3g} m/s at U = {speed} m/s)")
        arrays, filled = {}, {}
        for R in resolutions:
            grid = Grid(int(R))
            vf = average_cells(cells, grid, voxelise_hull(grid, hull))
            arrays[f"speed_{R}"] = vf.speed
            arrays[f"vector_{R}"] = vf.vector
            filled[str(R)] = vf.filled
        with atomic_path(case / "voxels.npz", suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        prov.update(converged=True, filled_voxels=filled, sample_s=round(time.perf_counter() - t1, 1),
                    max_speed_ratio=round(umax / speed, 4))
        sol = case / "solution"
        sol.mkdir(exist_ok=True)
        last = latest_time(case)
        for name in SOLUTION_FIELDS:
            shutil.copy2(last / name, sol / name)
    except OpenFOAMError as err:
        prov["failure"] = str(err)
    finally:
        prov["wall_s"] = round(time.perf_counter() - t0, 1)
        if not keep_fields:
            _slim(case)
        atomic_write_text(case / "provenance.json", json.dumps(prov, indent=1))
    return prov


def _slim(case: Path) -> None:
    """Drop the heavy parts of a finished case (mesh copy, time folders, processor folders)."""
    for p in case.iterdir():
        if p.is_dir() and (p.name.startswith("processor") or (p.name.replace(".", "", 1).isdigit() and p.name != "0")):
            shutil.rmtree(p)
    shutil.rmtree(case / "constant" / "polyMesh", ignore_errors=True)


def spread_order(values) -> list[float]:
    """``values`` reordered so every prefix spans their range: middle, ends, then midpoints of the
    widest gaps (a build stopped part-way still covers every speed band)."""
    vals = sorted(set(float(v) for v in values))
    if len(vals) <= 2:
        return vals[::-1]
    order = [len(vals) // 2, len(vals) - 1, 0]
    while len(order) < len(vals):
        taken = sorted(order)
        gaps = [(taken[i + 1] - taken[i], taken[i]) for i in range(len(taken) - 1) if taken[i + 1] - taken[i] > 1]
        width, lo = max(gaps)
        order.append(lo + width // 2)
    return [vals[i] for i in order]


def schedule(pairs) -> list[tuple[float, float]]:
    """Solving order: rounds of one speed (in :func:`spread_order`) over every heading, so the
    first round meshes each heading once and later rounds restart from a solved neighbour."""
    speeds = spread_order(s for s, _ in pairs)
    rank = {s: i for i, s in enumerate(speeds)}
    return sorted(pairs, key=lambda p: (rank[p[0]], p[1]))


def _solve_one(root: str, speed: float, angle: float, settings: CaseSettings, version: str, resolutions,
               keep_fields: bool, timeout: float | None) -> dict:
    """A worker's task: the heading's mesh (built once), then this condition."""
    root = Path(root)
    try:
        mesh_case = ensure_mesh(root, angle, settings)
    except OpenFOAMError as err:
        prov = {"speed": speed, "angle": angle, "mesh": settings.mesh, "converged": False, "failure": str(err)}
        case = root / condition_name(speed, angle)
        case.mkdir(parents=True, exist_ok=True)
        atomic_write_text(case / "provenance.json", json.dumps(prov, indent=1))
        return prov
    return solve_condition(root, mesh_case, speed, angle, settings, version, resolutions, keep_fields, timeout=timeout)


def _needs_solving(case: Path, retry_failed: bool) -> bool:
    prov = case / "provenance.json"
    if not prov.exists():
        return True
    try:
        p = json.loads(prov.read_text())
    except ValueError:
        return True
    if p.get("converged"):
        return not (case / "voxels.npz").exists()
    return retry_failed


def read_provenance(root: Path, pairs) -> dict[tuple[float, float], dict]:
    out = {}
    for s, a in pairs:
        f = root / condition_name(s, a) / "provenance.json"
        if f.exists():
            try:
                out[(s, a)] = json.loads(f.read_text())
            except ValueError:
                pass
    return out


def run_conditions(cases: Path, pairs, settings: CaseSettings, *, workers: int = 1, resolutions=SAMPLE_RESOLUTIONS,
                   keep_fields: bool = False, retry_failed: bool = False, progress: bool = True,
                   timeout: float | None = None) -> dict[tuple[float, float], dict]:
    """Solve every condition of ``pairs`` not already done; returns the provenance of all of them."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers: expected a whole number >= 1, got {workers!r}")
    version = require_openfoam()
    root = Path(cases) / settings.mesh
    root.mkdir(parents=True, exist_ok=True)
    todo = [p for p in schedule(pairs) if _needs_solving(root / condition_name(*p), retry_failed)]
    args = [(str(root), s, a, settings, version, tuple(resolutions), keep_fields, timeout) for s, a in todo]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(pairs), desc=f"rans {settings.mesh}", unit="cond")
    try:
        # a pool even for one worker: this process keeps the progress bar moving while cases solve
        import multiprocessing as mp
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if not args:
            return read_provenance(root, pairs)
        with ProcessPoolExecutor(max_workers=min(workers, len(args)), mp_context=mp.get_context("spawn")) as pool:
            pending = {pool.submit(_solve_one, *a) for a in args}
            while pending:
                done, pending = wait(pending, timeout=5.0, return_when=FIRST_COMPLETED)
                for f in done:
                    f.result()
                _update(bar, root, pairs)
    finally:
        if bar is not None:
            bar.close()
    return read_provenance(root, pairs)


def _update(bar, root: Path, pairs) -> None:
    """Conditions done, and the worst initial residual of the case solving now."""
    if bar is None:
        return
    done = sum((root / condition_name(s, a) / "provenance.json").exists() for s, a in pairs)
    bar.n = done
    infos = sorted(root.glob("U*/postProcessing/solverInfo/*/solverInfo.dat"), key=lambda p: p.stat().st_mtime)
    if infos:
        try:
            last = infos[-1].read_text().splitlines()[-1].split()
            vals = [float(v) for v in last[1:] if _floatish(v)]
            bar.set_postfix_str(f"{infos[-1].parts[-5]} it {last[0]} residual {max(vals[:-1] or [0]):.1e}")
        except (OSError, IndexError, ValueError):
            pass
    bar.refresh()


def _floatish(v: str) -> bool:
    try:
        float(v)
        return "e" in v or "." in v
    except ValueError:
        return False

