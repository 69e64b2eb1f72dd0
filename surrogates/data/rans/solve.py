"""One condition, solved: the heading's mesh (built once per mesh identity, under its lock), the
case folder, simpleFoam, the checks, the sampled voxels and the record of a finished run.

A run that did not finish (stopped, past ``--timeout``, a machine fault) raises and writes no
record; a mesh or solve that fails for the condition itself is recorded with the solver's reason.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...atomic import atomic_path, atomic_write_text
from ..geometry import Grid, HullGeometry, voxelise_hull
from .averaging import MEAN_TOLERANCE, average_run, averageable, wants_average
from .case import RHO_WATER, CaseSettings, write_flow_case
from .conditions import condition_name, solver_name
from .meshing import ensure_mesh, mesh_lock, read_mesh_info
from .processes import MachineFault
from .propulsion import disk_sources, fv_options_text
from .records import case_identity, check_voxels, read_record
from .restart import SOLUTION_FIELDS, keep_solution, nearest_solution, restart_fields
from .sampling import average_cells
from .solver import (
    OpenFOAMError,
    SolveTimeout,
    disk_full,
    forces_settled,
    free_mib,
    latest_time,
    read_cells,
    run_step,
    solve_report,
)
from .wall import yplus_on_patch

SAMPLE_RESOLUTIONS = (64, 128)


def _sample(case: Path, speed: float, resolutions, hull: HullGeometry) -> tuple[dict, dict, float]:
    """The solved cells of ``case`` averaged onto every grid of ``resolutions``: arrays for
    voxels.npz, filled voxels per grid, and max |U| / U."""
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
    return arrays, filled, umax / speed


def _write_voxels(case: Path, arrays: dict, speed: float, resolutions) -> None:
    with atomic_path(case / "voxels.npz", suffix=".npz") as tmp:
        np.savez_compressed(tmp, **arrays)
    problem = check_voxels(case / "voxels.npz", speed, resolutions)
    if problem:
        raise OpenFOAMError(f"{case}: sampled fields refused: {problem}")


def solve_condition(
    root: Path,
    mesh_case: Path,
    speed: float,
    angle: float,
    settings: CaseSettings,
    version: str,
    resolutions=SAMPLE_RESOLUTIONS,
    keep_fields: bool = False,
    hull: HullGeometry = HullGeometry(),
    timeout: float | None = None,
) -> dict:
    """Solve, check and sample one condition on the case folder the caller wrote
    (:func:`prepare_case`); writes and returns its provenance once the run finished.

    A run that did not finish (stopped, timed out, a machine fault) raises and writes nothing."""
    case = root / condition_name(speed, angle)
    t0 = time.perf_counter()
    identity = case_identity(settings, solver_name(version, settings.turbulence), hull, speed)
    restart = nearest_solution(root, speed, angle, identity)
    if restart is not None:
        restart_fields(case, restart[0], speed / restart[1])
    mesh_info = read_mesh_info(mesh_case) or {}
    prov = {
        "speed": speed,
        "angle": angle,
        "cells": mesh_info.get("cells"),
        "mesh": settings.mesh,
        "solver": solver_name(version, settings.turbulence),
        "residual_target": settings.residual,
        "identity": identity,
        "restart_from_speed": None if restart is None else restart[1],
        "converged": False,
        "layers": mesh_info.get("layers"),
        "swirl": bool(settings.propeller and settings.propeller.swirl),
        "bay_open": bool(settings.bay_open),
    }
    if settings.propeller is not None:
        prov.update(_load_disk(case, mesh_case, settings, hull, speed))
    # the disk's and the layers' cases: the small cross-flow components' residuals stall above the
    # target (Uz at 8e-4 from iteration 150 on the layered coarse mesh at 10 deg) while the forces settle
    settled = settings.propeller is not None or settings.layers or settings.bay_open
    # the open bay is averaged from the iteration its forces vary by < 1 % over the window
    tolerance = max(settings.force_tolerance, MEAN_TOLERANCE) if settings.bay_open else settings.force_tolerance
    monitor = (lambda: forces_settled(case, settings.force_window, tolerance)) if settled else None
    try:
        solve_s = _simple_foam(case, settings, timeout, monitor)
        rep = solve_report(case, settings.residual, settings.force_window, settings.force_tolerance)
        area = float(flow_area(hull))
        prov.update(
            iterations=rep.iterations,
            residuals={k: float(f"{v:.4g}") for k, v in rep.residuals.items()},
            cd=round(rep.cd, 5),
            cl=round(rep.cl, 5),
            solve_s=round(solve_s, 1),
            drag_n=round(rep.cd * 0.5 * RHO_WATER * speed**2 * area, 2),
            convergence=rep.how,
            force_variation=rep.force_variation,
        )
        shedding = averageable(rep.iterations, settings.max_iterations, rep.residuals, rep.force_variation)
        if wants_average(settings.bay_open, rep.converged, rep.force_variation < tolerance, shedding):
            mean = average_run(case, settings, rep.iterations, lambda: _simple_foam(case, settings, timeout))
            prov.update(mean.record)
            prov["solve_s"] = round(solve_s + mean.solve_s, 1)
            prov["drag_n"] = round(mean.forces.cd * 0.5 * RHO_WATER * speed**2 * area, 2)
            if not mean.forces.settled():
                raise OpenFOAMError(
                    f"{case}: not converged in the mean: the drag's mean over the two halves of "
                    f"{mean.forces.iterations} averaged iterations differs by {mean.forces.variation:.2%} "
                    f"(>= {MEAN_TOLERANCE:.0%})"
                )
            rep = None
        if settings.propeller is not None:
            prov.update(
                drag0_n=_drag0(root, speed, angle, prov["drag_n"], identity),
                thrust_deduction=_round(settings.propeller.thrust_deduction(speed), 4),
            )
        if rep is not None and not rep.converged:
            worst = max(rep.residuals, key=rep.residuals.get)
            raise OpenFOAMError(
                f"{case}: not converged in {rep.iterations} iterations "
                f"({worst} residual {rep.residuals[worst]:.2e} > target {settings.residual:g}; drag varied "
                f"{rep.force_variation:.2%} over the last {settings.force_window})"
            )
        try:
            prov.update(yplus_on_patch(case, latest_time(case)).as_record())
        except (OSError, ValueError, KeyError) as err:
            prov["yplus_error"] = str(err)[:200]
        t1 = time.perf_counter()
        arrays, filled, umax_ratio = _sample(case, speed, resolutions, hull)
        _write_voxels(case, arrays, speed, resolutions)
        prov.update(
            converged=True,
            filled_voxels=filled,
            sample_s=round(time.perf_counter() - t1, 1),
            max_speed_ratio=round(umax_ratio, 4),
        )
        keep_solution(case)
    except (SolveTimeout, MachineFault):
        raise
    except OpenFOAMError as err:
        if disk_full(case):
            raise MachineFault(f"{case}: no space left on device ({free_mib(case):.0f} MiB free): {err}") from None
        prov["failure"] = str(err)
    prov["wall_s"] = round(time.perf_counter() - t0, 1)
    prov["finished"] = True
    if not keep_fields:
        _slim(case)
    atomic_write_text(case / "provenance.json", json.dumps(prov, indent=1))
    return prov


def _simple_foam(case: Path, settings: CaseSettings, timeout: float | None, monitor=None) -> float:
    """simpleFoam on ``case`` (decomposed over ``settings.procs`` ranks when > 1); wall seconds."""
    if settings.procs > 1:
        run_step(case, "decomposePar", "-force")
        seconds = run_step(case, "simpleFoam", procs=settings.procs, timeout=timeout, monitor=monitor)
        run_step(case, "reconstructPar", "-latestTime")
        return seconds
    return run_step(case, "simpleFoam", timeout=timeout, monitor=monitor)


def _round(x, digits):
    return None if x is None else round(x, digits)


def _drag0(root: Path, speed: float, angle: float, drag: float, identity: dict) -> float | None:
    """The 0-deg drag at ``speed`` (N): this condition's own at 0 deg, else that of the finished
    0-deg case of the same identity beside it (None while there is none; the dataset fills it)."""
    if abs(angle) < 1e-9:
        return drag
    try:
        rec = json.loads((root / condition_name(speed, 0.0) / "provenance.json").read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(rec, dict) and rec.get("converged") and rec.get("identity") == identity
    return rec.get("drag_n") if ok else None


def flow_area(hull: HullGeometry) -> float:
    """The reference area of the force coefficients (the mid-section, m^2): Cd x q x area = drag."""
    from .hull_stl import section_area

    return section_area(hull)


def _load_disk(case: Path, mesh_case: Path, settings: CaseSettings, hull: HullGeometry, speed: float) -> dict:
    """Write the disk's loads at ``speed`` into ``case/constant/fvOptions``; returns their record."""
    with np.load(mesh_case / "disk.npz") as z:
        index, centres, volumes = z["index"], z["centres"], z["volumes"]
    prop = settings.propeller
    src = disk_sources(centres, volumes, prop, hull.stern_x, speed)
    text = (case / "constant" / "fvOptions").read_text()
    (case / "constant" / "fvOptions").write_text(text.rstrip() + "\n" + fv_options_text(src, RHO_WATER) + "\n")
    assert len(index) == src.cells
    return {
        "thrust_n": round(src.thrust_n, 2),
        "torque_nm": round(src.torque_nm, 2),
        "disk_cells": src.cells,
        "rpm": round(prop.rpm(speed), 2),
    }


def resample_condition(
    root: Path, mesh_case: Path, speed: float, angle: float, resolutions, hull: HullGeometry = HullGeometry()
) -> dict:
    """Add the grids of ``resolutions`` a converged case lacks, from its kept solution and its
    heading's mesh (no solve); returns the updated provenance."""
    case = root / condition_name(speed, angle)
    prov = read_record(case / "provenance.json")
    old = {}
    with np.load(case / "voxels.npz") as z:
        old = {k: z[k] for k in z.files}
    have = {int(k[6:]) for k in old if k.startswith("speed_")}
    lack = [int(r) for r in resolutions if int(r) not in have]
    poly = case / "constant" / "polyMesh"
    if poly.exists():
        shutil.rmtree(poly)
    shutil.copytree(mesh_case / "constant" / "polyMesh", poly)
    step = case / str(int(prov.get("iterations") or 1))
    step.mkdir(exist_ok=True)
    for name in SOLUTION_FIELDS:
        if (case / "solution" / name).exists():
            shutil.copy2(case / "solution" / name, step / name)
    try:
        arrays, filled, _ = _sample(case, speed, lack, hull)
        _write_voxels(case, {**old, **arrays}, speed, sorted(have | set(lack)))
    finally:
        _slim(case)
    prov["filled_voxels"] = {**(prov.get("filled_voxels") or {}), **filled}
    atomic_write_text(case / "provenance.json", json.dumps(prov, indent=1))
    return prov


def _slim(case: Path) -> None:
    """Drop the heavy parts of a finished case (mesh copy, time folders, processor folders)."""
    for p in case.iterdir():
        if p.is_dir() and (p.name.startswith("processor") or (p.name.replace(".", "", 1).isdigit() and p.name != "0")):
            shutil.rmtree(p)
    shutil.rmtree(case / "constant" / "polyMesh", ignore_errors=True)


@dataclass(frozen=True)
class Task:
    """One condition for a worker: ``action`` is ``solve`` or ``resample``."""

    root: str
    speed: float
    angle: float
    settings: CaseSettings
    version: str
    resolutions: tuple[int, ...]
    keep_fields: bool
    timeout: float | None
    hull: HullGeometry = HullGeometry()
    action: str = "solve"
    parent_pid: int = 0  # the build's PID: a worker whose parent is gone does nothing


def prepare_case(task: Task) -> Path:
    """Under the heading's mesh lock: the mesh (built if missing or of other settings) and a fresh
    case folder for the condition on a copy of it; returns the mesh case."""
    root = Path(task.root)
    with mesh_lock(root, task.angle, task.settings, task.speed):
        mesh_case = ensure_mesh(root, task.angle, task.settings, task.hull, task.speed)
        case = root / condition_name(task.speed, task.angle)
        if task.action == "solve":
            if case.exists():
                shutil.rmtree(case)  # an unfinished attempt, or a case of other settings
            write_flow_case(case, mesh_case, task.speed, task.angle, task.settings, task.hull)
    return mesh_case


def run_task(task: Task) -> dict:
    """A worker's job: mesh (once per heading), then solve or resample; returns the provenance.
    A mesh that fails for this heading is recorded as the condition's failure (it would fail again)."""
    root = Path(task.root)
    try:
        mesh_case = prepare_case(task)
    except (SolveTimeout, MachineFault):
        raise
    except OpenFOAMError as err:
        if disk_full(root):
            raise MachineFault(f"{root}: no space left on device ({free_mib(root):.0f} MiB free): {err}") from None
        identity = case_identity(
            task.settings, solver_name(task.version, task.settings.turbulence), task.hull, task.speed
        )
        prov = {
            "speed": task.speed,
            "angle": task.angle,
            "mesh": task.settings.mesh,
            "identity": identity,
            "converged": False,
            "finished": True,
            "failure": str(err),
        }
        case = root / condition_name(task.speed, task.angle)
        case.mkdir(parents=True, exist_ok=True)
        atomic_write_text(case / "provenance.json", json.dumps(prov, indent=1))
        return prov
    if task.action == "resample":
        with mesh_lock(root, task.angle, task.settings, task.speed):
            return resample_condition(root, mesh_case, task.speed, task.angle, task.resolutions, task.hull)
    return solve_condition(
        root,
        mesh_case,
        task.speed,
        task.angle,
        task.settings,
        task.version,
        task.resolutions,
        task.keep_fields,
        task.hull,
        task.timeout,
    )
