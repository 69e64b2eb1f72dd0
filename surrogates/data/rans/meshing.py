"""A heading's mesh: blockMesh, snappyHexMesh (with prism layers for a band of speeds), checkMesh,
and for the propelled hull the actuator disk's sector cellZones; built once per mesh identity in
a temporary folder, renamed into place, and recorded in ``mesh.json``."""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np

from ...atomic import atomic_write_text
from ..geometry import HullGeometry
from .case import CaseSettings, layer_band, write_mesh_case
from .conditions import mesh_name
from .locks import Lock
from .propulsion import disk_cells, write_cell_zones
from .records import mesh_identity, mismatch
from .solver import OpenFOAMError, check_mesh, run_step


def mesh_folder(root: Path, angle: float, settings: CaseSettings, speed: float) -> Path:
    band = layer_band(speed).name if settings.layers else None
    # an open bay's mesh beside the closed hull's of the same heading, never in its place
    return Path(root) / (mesh_name(angle, band) + ("_bay" if settings.bay_open else ""))


def mesh_lock(root: Path, angle: float, settings: CaseSettings, speed: float) -> Lock:
    folder = mesh_folder(root, angle, settings, speed)
    return Lock(folder.with_name(folder.name + ".lock"))


def read_mesh_info(mesh_case: Path) -> dict | None:
    try:
        info = json.loads((mesh_case / "mesh.json").read_text())
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) and isinstance(info.get("cells"), int) else None


def layer_coverage(snappy_log: Path) -> dict | None:
    """What snappyHexMesh reports of the hull's layers: the share of faces extruded, the mean
    number of layers and the overall thickness reached (% of the target); None without layers."""
    try:
        text = Path(snappy_log).read_text(errors="replace")
    except OSError:
        return None
    ext = re.findall(r"Extruding (\d+) out of (\d+) faces", text)
    rows = re.findall(r"^hull\s+(\d+)\s+([\d.]+)\s+([\d.eE+-]+)\s+([\d.]+)\s*$", text, re.M)
    if not ext or not rows:
        return None
    done, total = (int(v) for v in ext[-1])
    faces, layers, thick, pct = rows[-1]
    return {
        "faces_extruded": round(done / total, 4),
        "mean_layers": float(layers),
        "thickness_m": float(thick),
        "thickness_pct": float(pct),
    }


def _disk_zones(case: Path, settings: CaseSettings, hull: HullGeometry) -> dict:
    """The disk's cells (centres, volumes, indices) saved beside the mesh and its sector zones
    written into ``polyMesh/cellZones``; returns the counts for mesh.json."""
    from foamlib import FoamFieldFile

    (case / "0").mkdir(exist_ok=True)
    run_step(case, "postProcess", "-funcs", "(writeCellCentres writeCellVolumes)", "-time", "0")
    centres = np.asarray(FoamFieldFile(case / "0" / "C").internal_field, dtype=np.float64).reshape(-1, 3)
    vols = np.asarray(FoamFieldFile(case / "0" / "V").internal_field, dtype=np.float64).reshape(-1)
    prop = settings.propeller
    idx, _ = disk_cells(centres, prop, hull.stern_x)
    np.savez(case / "disk.npz", index=idx, centres=centres[idx], volumes=vols[idx])
    # zones split by sector once, here: the loads per speed are written with each flow case
    from .propulsion import disk_sources

    src = disk_sources(centres, vols, prop, hull.stern_x, 1.0)
    write_cell_zones(case / "constant" / "polyMesh", src.zones)
    shutil.rmtree(case / "0")
    return {"disk_cells": src.cells, "disk_volume_m3": round(src.volume_m3, 4)}


def ensure_mesh(
    root: Path, angle: float, settings: CaseSettings, hull: HullGeometry = HullGeometry(), speed: float = 1.0
) -> Path:
    """The meshed case of heading ``angle`` for the layer band of ``speed``, built once per mesh
    identity. Call it holding :func:`mesh_lock`: nothing else then builds, replaces or copies it."""
    final = mesh_folder(root, angle, settings, speed)
    ident = mesh_identity(settings, hull, speed)
    info = read_mesh_info(final)
    if info is not None and mismatch(info.get("identity") or {}, ident) is None:
        return final
    tmp = final.with_name(f".{final.name}.{os.getpid()}-{time.monotonic_ns()}")
    try:
        write_mesh_case(tmp, angle, settings, hull, speed)
        t0 = time.perf_counter()
        try:
            run_step(tmp, "blockMesh")
            run_step(tmp, "snappyHexMesh", "-overwrite")
            info = check_mesh(tmp)
            if settings.propeller is not None:
                info.update(_disk_zones(tmp, settings, hull))
        except (OpenFOAMError, ValueError) as err:
            kept = _keep_logs(tmp, final.parent / "logs" / final.name)
            kind = type(err) if isinstance(err, OpenFOAMError) else OpenFOAMError
            raise kind(str(err).replace(str(tmp), str(kept))) from None
        info["layers"] = layer_coverage(tmp / "log.snappyHexMesh")
        info["mesh_s"] = round(time.perf_counter() - t0, 1)
        info["levels"] = ident["levels"]
        info["identity"] = ident
        atomic_write_text(tmp / "mesh.json", json.dumps(info, indent=1))
        if final.exists():  # a killed run's half-built folder, or a mesh of other settings
            shutil.rmtree(final)
        os.rename(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def _keep_logs(case: Path, dest: Path) -> Path:
    """Copy ``case``'s ``log.*`` to ``dest`` (the case folder is about to be removed)."""
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for log in case.glob("log.*"):
            shutil.copy2(log, dest / log.name)
    except OSError:
        return case
    return dest
