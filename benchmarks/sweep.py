"""Cost of a checkpoint sweep per (checkpoint, condition), at 64^3 and 128^3 planning grids.

    python benchmarks/sweep.py [--checkpoint checkpoints/patchgan/model.ckpt] [--conditions 3]

Times, in one process, the two kinds of job ``evaluate.py`` runs: the shared baselines of a
condition (current with its random tie-breaks, cfd, the paper's A*; computed once however many
checkpoints are swept) and one checkpoint on one condition (pipeline prediction, resize, exact
search, scoring, reconstruction scores). A sweep of N checkpoints over C conditions costs about
C x baselines + N x C x per-checkpoint, divided by ``eval.n_jobs``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from evaluation.benchmark import BenchmarkSettings, run_condition
    from evaluation.sources import CheckpointSource
    from evaluation.timing import hardware_name
    from surrogates.data.build import ensure_synthetic

    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=str(ROOT / "checkpoints" / "patchgan" / "model.ckpt"))
    ap.add_argument("--slice", default=str(ROOT / "checkpoints" / "slice2d" / "model.ckpt"))
    ap.add_argument("--conditions", type=int, default=3)
    ap.add_argument("--resolutions", default="64,128")
    a = ap.parse_args()
    print(f"hardware: {hardware_name()}")
    for R in (int(r) for r in a.resolutions.split(",")):
        data = ROOT / "data" / f"synthetic_{R}.h5"
        ensure_synthetic(data, R)
        settings = BenchmarkSettings(dataset=str(data), paper_heuristic=True)
        src = CheckpointSource("swept", a.slice, a.checkpoint)
        idx = [7, 260, 512][: a.conditions]
        with tempfile.TemporaryDirectory() as tmp:
            run_condition(settings, [src], tmp, idx[0], True)  # warm-up: numba, models, FID encoder
        base, per = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for i in idx:
                t0 = time.perf_counter()
                run_condition(settings, [src], tmp, i, True, only=["current", "cfd", "cfd_paper_astar"])
                t1 = time.perf_counter()
                run_condition(settings, [src], tmp, i, True, only=["swept"])
                t2 = time.perf_counter()
                base.append(t1 - t0)
                per.append(t2 - t1)
        b, p = sum(base) / len(base), sum(per) / len(per)
        print(f"{R}^3 planning grid: baselines {b:.2f} s per condition (shared), one checkpoint {p:.2f} s per (checkpoint, condition); "
              f"ratio {p / b:.2f}; 20 checkpoints x 55 conditions on 2 jobs ~ {(55 * b + 20 * 55 * p) / 2 / 60:.1f} min")


if __name__ == "__main__":
    main()
