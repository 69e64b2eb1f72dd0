"""What a case folder claims, and whether to believe it.

A case records in ``provenance.json`` the settings that define it (:func:`case_identity`: mesh
name and levels, residual target, iteration cap, solver, case-template digest, hull, fluid); a
mesh records its own part in ``mesh.json``. A folder is reused only when its record is a whole,
well-typed object (:func:`read_record`), was written by a finished run, names the condition of
the folder, and its identity equals the one asked for (:func:`mismatch` names the first field that
differs). Its voxels must hold every sampled grid, non-negative magnitudes and a far field at
the condition's speed (:func:`check_voxels`).
"""

from __future__ import annotations

import hashlib
import math
import zipfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ...atomic import read_json_object
from ..geometry import HullGeometry
from .case import BACKGROUND_CELLS, HULL_END_LEVEL, MESHES, NU_WATER, TEMPLATE, CaseSettings, layer_band

CONDITION_ATOL = 5e-4  # m/s and deg: folder names carry 1e-3
FREESTREAM_RTOL = 0.03  # the water voxels on the cube's faces: median |v| / U within 3 %
REQUIRED = {"speed": (int, float), "angle": (int, float), "converged": (bool,), "identity": (dict,)}


class CaseRecordError(ValueError):
    """A case file that cannot be trusted; the message names the file and the field."""


MESH_FILES = ("system/blockMeshDict", "system/snappyHexMeshDict")


def template_digest(parts=("system", "constant", "0")) -> str:
    """12 hex digits over the template files (names and contents) of ``parts`` (folders, or
    single files such as ``system/snappyHexMeshDict``)."""
    h = hashlib.sha1()
    for part in parts:
        files = sorted((TEMPLATE / part).iterdir()) if (TEMPLATE / part).is_dir() else [TEMPLATE / part]
        for f in files:
            h.update(f"{f.relative_to(TEMPLATE)}\0".encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def mesh_identity(settings: CaseSettings, hull: HullGeometry = HullGeometry(), speed: float = 1.0) -> dict:
    """What decides a heading's mesh for the layer band of ``speed`` (the heading itself is in
    the folder name): levels, template, hull, layers and the disk's ring."""
    prop = settings.propeller
    disk = (
        None
        if prop is None
        else {k: getattr(prop, k) for k in ("diameter_m", "hub_diameter_m", "gap_m", "thickness_m", "sectors")}
    )
    return {
        "mesh": settings.mesh,
        "levels": asdict(MESHES[settings.mesh]),
        "template": template_digest(MESH_FILES),
        "hull": asdict(hull),
        "layers": asdict(layer_band(speed)) if settings.layers else None,
        "disk": disk,
        "hull_end_level": HULL_END_LEVEL if settings.layers else None,
        # only a refined (or coarsened) background is named: the dataset's cases keep their identity
        **({"background_cells": settings.background_cells} if settings.background_cells != BACKGROUND_CELLS else {}),
        **({"bay_open": True} if settings.bay_open else {}),
    }


def case_identity(settings: CaseSettings, solver: str, hull: HullGeometry = HullGeometry(), speed: float = 1.0) -> dict:
    """What decides a solved condition beside its (speed, angle)."""
    return {
        **mesh_identity(settings, hull, speed),
        "template": template_digest(),
        "residual_target": settings.residual,
        "max_iterations": int(settings.max_iterations),
        "solver": solver,
        "nu_m2_s": NU_WATER,
        "propeller": None if settings.propeller is None else asdict(settings.propeller),
        "force_window": settings.force_window,
        "force_tolerance": settings.force_tolerance,
    }


def mismatch(recorded: dict, wanted: dict, prefix: str = "") -> str | None:
    """The first field where ``recorded`` differs from ``wanted``, as ``field: got X, expected Y``."""
    for key, want in wanted.items():
        got = recorded.get(key, "<missing>") if isinstance(recorded, dict) else "<missing>"
        if isinstance(want, dict) and isinstance(got, dict):
            sub = mismatch(got, want, f"{prefix}{key}.")
            if sub:
                return sub
        elif got != want:
            return f"{prefix}{key}: got {got!r}, expected {want!r}"
    return None


def read_record(path: Path) -> dict:
    """The provenance of ``path``, checked for shape and types; CaseRecordError naming the field."""
    path = Path(path)
    rec = read_json_object(path, "a case record", CaseRecordError)
    for key, types in REQUIRED.items():
        if key not in rec:
            raise CaseRecordError(f"{path}: field {key!r} missing; expected {'/'.join(t.__name__ for t in types)}")
        if not isinstance(rec[key], types) or (bool not in types and isinstance(rec[key], bool)):
            raise CaseRecordError(
                f"{path}: field {key!r} is {rec[key]!r}; expected {'/'.join(t.__name__ for t in types)}"
            )
    if not (math.isfinite(rec["speed"]) and rec["speed"] > 0):
        raise CaseRecordError(f"{path}: field 'speed' is {rec['speed']!r}; expected a finite speed > 0 m/s")
    if not rec["converged"] and not isinstance(rec.get("failure"), str):
        raise CaseRecordError(f"{path}: field 'failure' missing; an unconverged case records the solver's reason")
    return rec


def reuse_problem(rec: dict, speed: float, angle: float, identity: dict) -> str | None:
    """Why the record cannot stand for condition (``speed``, ``angle``) solved as ``identity``."""
    if abs(rec["speed"] - speed) > CONDITION_ATOL or abs(rec["angle"] - angle) > CONDITION_ATOL:
        return f"it holds U={rec['speed']:g} m/s, angle={rec['angle']:g} deg, not this condition"
    diff = mismatch(rec["identity"], identity)
    return None if diff is None else f"solved with other settings ({diff})"


def freestream_ratio(speed_field: np.ndarray, solid: np.ndarray | None = None) -> float:
    """Median |v| over the water voxels of the cube's six faces (m/s): the far field."""
    v = np.asarray(speed_field, np.float32)
    shell = np.ones(v.shape, bool)
    shell[1:-1, 1:-1, 1:-1] = False
    if solid is not None:
        shell &= ~solid
    return float(np.median(v[shell]))


def check_voxels(path: Path, speed: float, resolutions) -> str | None:
    """Why ``voxels.npz`` at ``path`` cannot be used for a condition of ``speed`` m/s at
    ``resolutions``, or None. Reads the file (a truncated one is reported, not raised)."""
    path = Path(path)
    if not path.exists():
        return f"{path.name} missing"
    try:
        with np.load(path) as z:
            have = sorted(int(k[6:]) for k in z.files if k.startswith("speed_"))
            lack = [int(r) for r in resolutions if int(r) not in have]
            if lack:
                return f"{path}: no field at {', '.join(f'{r}^3' for r in lack)} (sampled at {have})"
            for r in resolutions:
                s = z[f"speed_{int(r)}"]
                if not np.isfinite(s).all():
                    return f"{path}: speed_{r} holds NaN or inf; expected finite magnitudes"
                if (s < 0).any():
                    return f"{path}: speed_{r} holds negative magnitudes (min {float(s.min()):.3g} m/s); expected >= 0"
                far = freestream_ratio(s) / speed
                if abs(far - 1) > FREESTREAM_RTOL:
                    return (
                        f"{path}: speed_{r} far field is {far:.3f} U at U = {speed:g} m/s; expected 1 within "
                        f"{FREESTREAM_RTOL:.0%} (a solve of another speed?)"
                    )
    except (OSError, ValueError, zipfile.BadZipFile, KeyError, EOFError) as err:
        return f"{path}: unreadable ({type(err).__name__}: {err}); expected the sampled fields"
    return None
