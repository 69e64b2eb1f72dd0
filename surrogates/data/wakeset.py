"""Import WAKESET (ANSYS Fluent ASCII cell exports, CC-BY-4.0) into a dataset file.

One CSV per condition, in a file or a folder named like ``Forward_0100_ms_Angle_00_CUBE_128``
(speed digits times ``speed_scale`` m/s; angle in degrees). Columns (case, ``-`` or ``_`` free):
cellnumber, x-coordinate, y-coordinate, z-coordinate, velocity-magnitude, x-velocity, y-velocity,
z-velocity, total-pressure, static-pressure. Cells inside the hull are absent from the export, so
voxels with no cell within ``max_distance`` are marked solid (the union over all conditions).
Plane exports under ``Planes/{Vertical,Horizontal}/`` are not volume data and are skipped.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .dataset import DatasetHeader, write_dataset
from .geometry import HullGeometry

# the angle may carry decimals (Angle_05.5 is 5.5 deg, never 5); what follows it is _ or the end
NAME_RE = re.compile(r"forward_(\d+)_ms_angle_(\d+(?:\.\d+)?)(?![\d.])(?:_cube_(\d+))?", re.IGNORECASE)
MIN_CELL_SHARE = 0.9  # a condition with fewer cells than this share of the median is a cut export
REQUIRED_COLUMNS = ("x-coordinate", "y-coordinate", "z-coordinate", "velocity-magnitude")
VECTOR_COLUMNS = ("x-velocity", "y-velocity", "z-velocity")


class WakesetError(ValueError):
    """A WAKESET export that cannot be imported; the message names the file and column."""


@dataclass(frozen=True)
class WakesetCase:
    path: Path  # the CSV
    speed: float  # m/s
    angle: float  # deg


def normalise_header(name: str) -> str:
    return name.strip().strip('"').lower().replace("_", "-").replace(" ", "-")


def find_cases(root: str | Path, speed_scale: float = 0.01, skip_bad: bool = False) -> list[WakesetCase]:
    """All condition CSVs under ``root``, sorted by (speed, angle).

    Every CSV outside ``Planes/`` must be named (itself or by a folder above it) like
    ``Forward_0100_ms_Angle_00_CUBE_128`` with a positive speed: one that is not is an error
    listing them all, or with ``skip_bad`` is left out and listed on stdout."""
    root = Path(root)
    if not root.is_dir():
        raise WakesetError(f"{root}: expected a folder of WAKESET exports")
    if not (np.isfinite(speed_scale) and speed_scale > 0):
        raise WakesetError(
            f"--speed-scale: expected a finite number > 0 (m/s per unit of the name's digits), got {speed_scale}"
        )
    cases: dict[Path, WakesetCase] = {}
    bad: list[str] = []
    for csv in sorted(root.rglob("*.csv")):
        if "planes" in (p.lower() for p in csv.relative_to(root).parts[:-1]):
            continue
        # The condition is named by the file itself or by the nearest folder above it.
        for part in [csv.stem] + [p.name for p in csv.relative_to(root).parents if p.name]:
            m = NAME_RE.search(part)
            if m:
                break
        else:
            bad.append(f"{csv.relative_to(root)} (no Forward_<digits>_ms_Angle_<deg> in its name or folders)")
            continue
        speed = float(m.group(1)) * speed_scale
        if speed <= 0:
            bad.append(f"{csv.relative_to(root)} (speed {speed:g} m/s)")
            continue
        cases[csv] = WakesetCase(csv, speed, float(m.group(2)))
    if bad:
        if not skip_bad:
            raise WakesetError(
                f"{root}: {len(bad)} CSV(s) not named as a condition, e.g. {bad[0]}; rename them "
                f"or pass --skip-bad to leave them out ({'; '.join(bad[:5])})"
            )
        print(f"{root}: left out {len(bad)} CSV(s) not named as a condition: " + "; ".join(bad))
    if not cases:
        raise WakesetError(f"{root}: no CSV named like Forward_0100_ms_Angle_00_CUBE_128 found")
    found = sorted(cases.values(), key=lambda c: (c.speed, c.angle, str(c.path)))
    keys = [(c.speed, c.angle) for c in found]
    dup = {k for k in keys if keys.count(k) > 1}
    if dup:
        raise WakesetError(f"{root}: several CSVs for the same condition(s) {sorted(dup)}")
    return found


def read_cells(path: Path, want_vectors: bool = False) -> dict[str, np.ndarray]:
    """Columns of one Fluent cell export as float64 arrays, keyed by normalised header."""
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        header = fh.readline()
    cols = [normalise_header(h) for h in header.split(",")]
    need = list(REQUIRED_COLUMNS) + (list(VECTOR_COLUMNS) if want_vectors else [])
    for c in need:
        if c not in cols:
            raise WakesetError(f"{path}: column '{c}' missing; expected columns {list(need)}, found {cols}")
    idx = [cols.index(c) for c in need]
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=idx, ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise WakesetError(f"{path}: unreadable numeric data in columns {need}: {exc}") from exc
    if data.shape[0] == 0:
        raise WakesetError(f"{path}: no cell rows")
    if not np.isfinite(data).all():
        bad = [need[j] for j in range(len(need)) if not np.isfinite(data[:, j]).all()]
        raise WakesetError(f"{path}: column(s) {bad}: expected finite values, found NaN or inf")
    n_unique = len(np.unique(data[:, :3], axis=0))
    if n_unique != len(data):
        raise WakesetError(
            f"{path}: {len(data) - n_unique} cells share their coordinates with another; expected one row per cell"
        )
    return {c: data[:, j] for j, c in enumerate(need)}


def check_cell_counts(cases: list[WakesetCase], skip_bad: bool = False) -> list[WakesetCase]:
    """Refuse (or with ``skip_bad`` leave out, listed) conditions whose export has fewer than
    :data:`MIN_CELL_SHARE` of the median count of cell rows: a cut download would otherwise turn
    its missing half into "hull" for every condition."""
    counts = []
    for c in cases:
        with open(c.path, "rb") as fh:
            counts.append(sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b"")))
    med = float(np.median(counts))
    short = [(c, n) for c, n in zip(cases, counts) if n < MIN_CELL_SHARE * med]
    if short and not skip_bad:
        c, n = short[0]
        raise WakesetError(
            f"{c.path}: {n} rows against a median of {med:.0f} over {len(cases)} conditions "
            f"(under {MIN_CELL_SHARE:.0%}): a cut export; replace it or pass --skip-bad ({len(short)} such file(s))"
        )
    for c, n in short:
        print(f"{c.path}: left out, {n} rows against a median of {med:.0f}")
    gone = {id(c) for c, _ in short}
    return [c for c in cases if id(c) not in gone]


def import_wakeset(
    root: str | Path,
    out: str | Path,
    *,
    resolution: int = 128,
    speed_scale: float = 0.01,
    domain_m: float | None = None,
    origin_m: tuple[float, float, float] | None = None,
    max_distance_voxels: float = 0.9,
    vectors: bool = False,
    dtype: str = "float16",
    hull: HullGeometry = HullGeometry(),
    hull_centre_m: tuple[float, float, float] | None = None,
    skip_bad: bool = False,
) -> Path:
    """Map every condition's cells onto an R^3 grid by nearest neighbour and write a dataset.

    The grid is a cube of ``domain_m`` (default: the largest extent of the first export's cell
    centres plus one median cell spacing, the cells' own extent) with corner ``origin_m``
    (default: centred on the cells' bounding box). A voxel whose nearest
    cell centre is further than ``max_distance_voxels`` voxel edges has no data. The hull is the
    largest 26-connected region of no-data voxels and becomes solid; smaller no-data regions
    away from it are gaps in the export (cells missing) and take their nearest cell's values.

    The goal follows the generator's rule (the voxel holding the bay opening's centre, or the
    first traversable one below it) with the hull centred at ``hull_centre_m`` in the export's
    coordinates: by default the origin when the hull's voxels contain it (the XLUUV-centred frame
    of the paper's domain), else the centre of the hull voxels' bounding box.
    """
    if isinstance(resolution, bool) or int(resolution) != resolution or not 8 <= int(resolution) <= 512:
        raise WakesetError(f"--resolution: expected a whole number in 8..512, got {resolution}")
    for name, v in (("--domain", None if domain_m is None else [domain_m]), ("--origin", origin_m)):
        if v is not None and not (len(v) in (1, 3) and np.isfinite(np.asarray(v, float)).all()):
            raise WakesetError(f"{name}: expected finite numbers, got {v}")
    if domain_m is not None and domain_m <= 0:
        raise WakesetError(f"--domain: expected a cube edge > 0 m, got {domain_m}")
    cases = check_cell_counts(find_cases(root, speed_scale, skip_bad), skip_bad)
    first = read_cells(cases[0].path)
    pts0 = np.stack([first[c] for c in REQUIRED_COLUMNS[:3]], axis=1)
    lo, hi = pts0.min(0), pts0.max(0)
    if domain_m is None:
        sample = pts0[:: max(1, len(pts0) // 4000)]
        spacing = float(np.median(cKDTree(pts0).query(sample, k=2)[0][:, 1]))
        domain_m = float((hi - lo).max()) + spacing
    if origin_m is None:
        origin_m = tuple(0.5 * (lo + hi) - 0.5 * domain_m)
    R = int(resolution)
    h = domain_m / R
    axes = [origin_m[a] + (np.arange(R) + 0.5) * h for a in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)

    # Stream: each condition is mapped and written before the next is read (1,091 x 128^3 would
    # not fit in memory); the solid mask, the union of no-data voxels, is final after the last.
    nodata = np.zeros(R**3, bool)
    hull_size = [0]

    def samples():
        for i, case in enumerate(cases):
            cells = first if i == 0 and not vectors else read_cells(case.path, vectors)
            pts = np.stack([cells[c] for c in REQUIRED_COLUMNS[:3]], axis=1)
            dist, nn = cKDTree(pts).query(centres, k=1, workers=-1)
            missing = hull_region(dist > max_distance_voxels * h, R)
            if i == 0:
                hull_size[0] = int(missing.sum())
            elif not 0.5 * hull_size[0] <= missing.sum() <= 2 * hull_size[0] + 8:
                raise WakesetError(
                    f"{case.path}: its hull region is {int(missing.sum())} voxels against {hull_size[0]} in "
                    f"{cases[0].path.name}: the export does not cover the domain as the others do"
                )
            nodata[:] |= missing
            v = cells["velocity-magnitude"][nn].astype(np.float32)
            v[missing] = 0.0
            if vectors:
                vec = np.stack([cells[c][nn] for c in VECTOR_COLUMNS]).astype(np.float32)
                vec[:, missing] = 0.0
                yield i, case.speed, case.angle, (v.reshape(R, R, R), vec.reshape(3, R, R, R))
            else:
                yield i, case.speed, case.angle, v.reshape(R, R, R)

    def header() -> DatasetHeader:
        solid = nodata.reshape(R, R, R)
        if solid.all():
            raise WakesetError(f"{root}: no voxel has data within {max_distance_voxels} voxels; check domain/origin")
        return DatasetHeader(
            resolution=R,
            solid=solid,
            goal_index=_goal_from_solid(solid, np.asarray(origin_m), h, hull, hull_centre_m),
            domain_m=(domain_m,) * 3,
            origin_m=tuple(float(v) for v in origin_m),
            source="wakeset-csv",
            metadata={"root": str(root), "speed_scale": speed_scale, "files": [str(c.path) for c in cases]},
        )

    return write_dataset(out, header, samples(), len(cases), dtype=dtype, vectors=vectors, resolution=R)


def hull_region(nodata: np.ndarray, R: int) -> np.ndarray:
    """(R^3,) bool: the largest 26-connected region of no-data voxels (the hull, absent from the
    export); other no-data voxels are gaps, left to their nearest cell."""
    from scipy import ndimage

    m = nodata.reshape(R, R, R)
    if not m.any():
        return nodata
    labels, n = ndimage.label(m, structure=np.ones((3, 3, 3), bool))
    if n <= 1:
        return nodata
    sizes = np.bincount(labels.ravel())[1:]
    return (labels == 1 + int(np.argmax(sizes))).ravel()


def _goal_from_solid(
    solid: np.ndarray, origin: np.ndarray, h: float, hull: HullGeometry, centre_m=None
) -> tuple[int, int, int]:
    """The generator's goal rule (``geometry.goal_voxel``) with the hull centred at ``centre_m``."""
    from .geometry import Grid, goal_voxel

    R = solid.shape[0]
    if centre_m is None:
        idx = np.argwhere(solid)
        lo, hi = origin + idx.min(0) * h, origin + (idx.max(0) + 1) * h
        centre_m = np.zeros(3) if ((lo <= 0) & (hi >= 0)).all() else 0.5 * (lo + hi)
    grid = Grid(R, (R * h,) * 3, tuple(float(v) for v in np.asarray(origin) - np.asarray(centre_m, float)))
    try:
        return tuple(int(v) for v in goal_voxel(grid, solid, hull))
    except ValueError as err:
        raise WakesetError(f"goal_index: {err}") from err
