"""Training tables of N solved conditions, nested, for the curve of planning benefit against CFD
budget: which N of a split's training conditions a user with N CFD solves would have run.

The rule is greedy maximin spacing in (U, theta) on the grid's own steps (0.5 m/s and 5 deg count
as one unit each, so a speed step and a heading step weigh alike): start from the training
condition nearest the centre of the range, then add, one at a time, the condition farthest from
every one chosen so far (ties to the lower speed, then the lower heading). Each N's table is the
first N of that order, so the tables are nested (the 11 inside the 22 inside the 33 ...), and the
validation and held-out conditions stay the split's own.

    python -m surrogates.data.budget datasets/rans/split_128.json --sizes 11,22,33,66 \\
        --out-dir datasets/rans/budget
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

SPEED_UNIT = 0.5  # m/s: one step of the dataset's speed grid
ANGLE_UNIT = 5.0  # deg: one step of its heading grid


def maximin_order(pairs, speed_unit: float = SPEED_UNIT, angle_unit: float = ANGLE_UNIT) -> list[tuple[float, float]]:
    """``pairs`` [(U m/s, theta deg), ...] in greedy maximin order (module docstring)."""
    pts = np.array([(float(s), float(a)) for s, a in pairs], float)
    if len(pts) == 0:
        raise ValueError("budget: no training conditions to choose from")
    if len(np.unique(pts, axis=0)) != len(pts):
        raise ValueError("budget: a training condition is listed twice")
    x = pts / np.array([speed_unit, angle_unit])
    # lexicographic tie-break: (speed, heading) ascending, by position in this sorted order
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    x, pts = x[order], pts[order]
    centre = 0.5 * (x.min(0) + x.max(0))
    chosen = [int(np.argmin(np.linalg.norm(x - centre, axis=1)))]
    dist = np.linalg.norm(x - x[chosen[0]], axis=1)
    while len(chosen) < len(x):
        dist[chosen] = -1.0
        nxt = int(np.argmax(dist))  # argmax takes the first maximum: the lower speed, then heading
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(x - x[nxt], axis=1))
    return [(float(pts[i, 0]), float(pts[i, 1])) for i in chosen]


def nested_splits(split: dict, sizes) -> dict[int, dict]:
    """{N: split} with the first N of the training conditions' maximin order as ``train`` and the
    split's own ``val`` and ``test``; N must not exceed the training conditions."""
    train = split.get("train") or []
    order = maximin_order(train)
    out = {}
    for n in sorted({int(s) for s in sizes}):
        if not 1 <= n <= len(order):
            raise ValueError(
                f"--sizes: {n} training conditions asked; the split has {len(order)} (expected 1..{len(order)})"
            )
        out[n] = {"train": [list(p) for p in order[:n]], "val": split.get("val", []), "test": split.get("test", [])}
    return out


def main(argv=None) -> int:
    from ..atomic import atomic_write_text
    from ..cli import run_cli

    ap = argparse.ArgumentParser(prog="python -m surrogates.data.budget", description=__doc__.split("\n\n")[0])
    ap.add_argument("split", help="a split file (train / val / test), e.g. datasets/rans/split_128.json")
    ap.add_argument("--sizes", default="11,22,33,66", help="training-table sizes N, comma-separated")
    ap.add_argument("--out-dir", required=True, help="folder of the split_N<n>.json files written")
    a = ap.parse_args(argv)

    def run() -> int:
        src = Path(a.split)
        split = json.loads(src.read_text())
        out = Path(a.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for n, s in nested_splits(split, [x for x in a.sizes.split(",") if x.strip()]).items():
            path = out / f"{src.stem}_N{n}.json"
            atomic_write_text(path, json.dumps(s, indent=1))
            print(
                f"wrote {path}: {n} training conditions (maximin in U / {SPEED_UNIT:g} m/s, theta / {ANGLE_UNIT:g} deg)"
            )
        return 0

    return run_cli(run, "python -m surrogates.data.budget")


if __name__ == "__main__":
    sys.exit(main())
