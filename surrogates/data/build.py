"""Build and summarise dataset files: the functions behind ``python -m surrogates.data``."""

from __future__ import annotations

import os
import time
from collections import deque
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .dataset import DatasetHeader, load_dataset, write_dataset
from .geometry import Grid, HullGeometry
from .ranges import condition_grid
from .sampling import _AngleCache, _make_field, synthesize_many
from .synthetic import SOURCE_TAG, WakeParameters

DEFAULT_SPEEDS = "0.1:5.0:0.1"
DEFAULT_ANGLES = "0:50:5"


def build_synthetic(
    out: str | Path,
    resolution: int = 64,
    speeds: str = DEFAULT_SPEEDS,
    angles: str = DEFAULT_ANGLES,
    *,
    dtype: str = "float16",
    params: WakeParameters = WakeParameters(),
    progress: bool = False,
    workers: int = 1,
) -> tuple[Path, float]:
    """Write the synthetic dataset for every (speed, angle) pair; returns (path, seconds).

    ``workers`` > 1 synthesises the angles in that many processes (the same fields, bit for bit:
    each is a pure function of its condition); the file is written by this process."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers={workers!r}: expected a whole number >= 1")
    t0 = time.perf_counter()
    sp, an = condition_grid(speeds, angles)
    hull = HullGeometry()
    grid = Grid(int(resolution))
    probe = _AngleCache(grid, hull, params)
    header = DatasetHeader(
        resolution=grid.resolution,
        solid=probe.solid,
        goal_index=probe.goal,
        domain_m=tuple(grid.domain_m),
        origin_m=tuple(grid.origin_m),
        source=SOURCE_TAG,
        metadata={"generator": SOURCE_TAG, "parameters": asdict(params), "hull": asdict(hull)},
    )
    if workers > 1 and len(np.unique(an)) > 1:
        gen = _synthesize_parallel(sp, an, int(resolution), hull, params, dtype, workers)
    else:
        gen = (
            (i, f.speed, f.angle, f.velocity) for i, f in synthesize_many(sp, an, resolution, hull=hull, params=params)
        )
    if progress:
        from tqdm import tqdm

        gen = tqdm(gen, total=len(sp), desc=f"synth {resolution}^3", unit="cond")
    path = write_dataset(out, header, gen, len(sp), dtype=dtype)
    return path, time.perf_counter() - t0


def _angle_group(resolution: int, hull: HullGeometry, params: WakeParameters, dtype: str, items: list) -> list:
    """The fields of one angle's conditions, ``items`` = [(index, speed, angle)], in ``dtype``."""
    cache = _AngleCache(Grid(resolution), hull, params)
    return [(i, s, a, _make_field(cache, s, a).velocity.astype(dtype)) for i, s, a in items]


def _synthesize_parallel(sp, an, resolution, hull, params, dtype, workers):
    """(index, speed, angle, velocity) for every condition, one angle per task across
    ``workers`` spawned processes, yielded as each angle finishes in angle order."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    groups = [[(int(i), float(sp[i]), float(an[i])) for i in np.flatnonzero(an == a)] for a in np.unique(an)]
    with ProcessPoolExecutor(max_workers=min(workers, len(groups)), mp_context=mp.get_context("spawn")) as pool:
        futures = deque(pool.submit(_angle_group, resolution, hull, params, dtype, g) for g in groups)
        while futures:  # popped, so each angle's volumes are freed once written
            yield from futures.popleft().result()


def default_workers() -> int:
    """Processes for building a dataset: two where the machine has them."""
    return max(1, min(2, os.cpu_count() or 1))


@dataclass
class DatasetSummary:
    path: str
    source: str
    conditions: int
    resolution: int
    voxel_m: float
    size_mb: float
    speeds: tuple[float, float, int]  # min, max, distinct
    angles: tuple[float, float, int]
    solid_voxels: int
    goal_index: tuple[int, int, int]
    velocity_min: float  # m/s over traversable voxels, all conditions
    velocity_max: float
    normalised_mean: float  # v / U
    normalised_std: float
    high_velocity_fraction: float  # mean over conditions of fraction v >= median + std

    def text(self) -> str:
        s, a = self.speeds, self.angles
        return "\n".join(
            [
                f"dataset       {self.path}",
                f"source        {self.source}",
                f"conditions    {self.conditions} ({s[2]} speeds {s[0]:.2f}-{s[1]:.2f} m/s x "
                f"{a[2]} angles {a[0]:.0f}-{a[1]:.0f} deg)",
                f"resolution    {self.resolution}^3, voxel {self.voxel_m:.3f} m",
                f"size on disk  {self.size_mb:.1f} MB",
                f"hull          {self.solid_voxels} solid voxels, goal voxel {self.goal_index}",
                f"velocity      {self.velocity_min:.3f} to {self.velocity_max:.3f} m/s (traversable voxels)",
                f"v / U         mean {self.normalised_mean:.4f}, std {self.normalised_std:.4f}",
                f"high-velocity voxels (v >= median + std): {100 * self.high_velocity_fraction:.3f} % of traversable",
            ]
        )


def summarise(path: str | Path) -> DatasetSummary:
    """Read every condition once and summarise the dataset."""
    ds = load_dataset(path)
    free = ~ds.solid
    vmin, vmax, means, stds, hv = np.inf, -np.inf, [], [], []
    for i in range(ds.n_conditions):
        v = ds.velocity[i][free]
        u = float(ds.speed[i])
        vmin, vmax = min(vmin, float(v.min())), max(vmax, float(v.max()))
        means.append(float(v.mean()) / u)
        stds.append(float(v.std()) / u)
        hv.append(float((v >= np.median(v) + v.std()).mean()))
    ds.close()
    return DatasetSummary(
        path=str(path),
        source=ds.source,
        conditions=ds.n_conditions,
        resolution=ds.resolution,
        voxel_m=ds.voxel_m,
        size_mb=Path(path).stat().st_size / 1e6,
        speeds=(float(ds.speed.min()), float(ds.speed.max()), len(np.unique(ds.speed))),
        angles=(float(ds.angle.min()), float(ds.angle.max()), len(np.unique(ds.angle))),
        solid_voxels=int(ds.solid.sum()),
        goal_index=ds.goal_index,
        velocity_min=vmin,
        velocity_max=vmax,
        normalised_mean=float(np.mean(means)),
        normalised_std=float(np.mean(stds)),
        high_velocity_fraction=float(np.mean(hv)),
    )


def ensure_synthetic(path: str | Path, resolution: int = 64, **kw) -> Path:
    """The dataset at ``path``, built with the default conditions when the file is missing.

    A file an older version of the generator wrote (``source`` ``synthetic-wake-vN`` other than
    the current tag) is moved aside to ``<stem>.<old source>.h5``, never overwritten, and the
    dataset is rebuilt, so caches and checkpoints never silently mix generator versions.
    Files from any other source (WAKESET imports, user files) are used as they are.
    """
    path = Path(path)
    if path.exists():
        ds = load_dataset(path)
        old = ds.source
        ds.close()
        if not (old.startswith("synthetic-wake-") and old != SOURCE_TAG):
            return path
        aside = path.with_name(f"{path.stem}.{old}{path.suffix}")
        print(f"{path}: made by {old}, the generator is now {SOURCE_TAG}; moved to {aside} and rebuilding", flush=True)
        os.replace(path, aside)
    kw.setdefault("workers", default_workers())
    build_synthetic(path, resolution, progress=True, **kw)
    return path
