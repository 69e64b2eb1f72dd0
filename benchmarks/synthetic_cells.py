"""Cell-average refinement benchmark: python benchmarks/synthetic_cells.py [--resolutions 32,64]

For each resolution, builds the normalised field (U = 1 m/s) at every heading angle twice in one
process: averaging every voxel over its sub-points, and averaging only the voxels that differ from
the free stream (the generator's default, ``REFINE_TOLERANCE``). Prints both wall times, their
ratio, and the largest difference between the two fields in units of U.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import surrogates.data.synthetic as synthetic
from surrogates.data.geometry import Grid, HullGeometry
from surrogates.data.ranges import parse_range
from surrogates.data.sampling import _AngleCache
from surrogates.data.synthetic import WakeParameters


def build(resolution: int, angles: np.ndarray, tolerance: float) -> tuple[float, list[np.ndarray]]:
    """Wall seconds and the (R, R, R) speed fields (m/s at U = 1) for every angle."""
    saved = synthetic.REFINE_TOLERANCE
    synthetic.REFINE_TOLERANCE = tolerance
    try:
        t = time.perf_counter()
        cache = _AngleCache(Grid(resolution), HullGeometry(), WakeParameters())
        fields = [cache.field(1.0, float(a)) for a in angles]
        return time.perf_counter() - t, fields
    finally:
        synthetic.REFINE_TOLERANCE = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="32,64")
    ap.add_argument("--angles", default="0:50:5")
    args = ap.parse_args()
    angles = parse_range(args.angles, "angles")
    for r in (int(x) for x in args.resolutions.split(",")):
        full_s, full = build(r, angles, -1.0)  # every voxel counts as busy
        fast_s, fast = build(r, angles, synthetic.REFINE_TOLERANCE)
        diff = max(float(np.abs(a - b).max()) for a, b in zip(full, fast))
        print(
            f"{r}^3, {len(angles)} angles: every voxel {full_s:.2f} s, refined only {fast_s:.2f} s, "
            f"ratio {full_s / fast_s:.1f}x; largest |v_full - v_refined| / U = {diff:.1e}"
        )


if __name__ == "__main__":
    main()
