"""Does the checkpoints' ranking hold on another planning grid? python -m studies.grid_ranking A.csv B.csv

A, B: two reports' ``tables/table_reconstruction_vs_utility.csv`` over the same checkpoints (e.g.
64^3 and 128^3). Prints Spearman's rho of their energy benefit across the checkpoints both hold,
with a 95 % interval that resamples training runs and checkpoints within runs (a checkpoint's run
is the part of its row name before ``_epoch``), and each grid's mean benefit.
"""

from __future__ import annotations

import csv
import sys

import numpy as np

from evaluation.report.bootstrap import hierarchical_draws, percentile_interval
from evaluation.report.correlation import rank_correlation


def benefits(path: str) -> dict[str, float]:
    with open(path) as fh:
        return {
            r["checkpoint"]: float(r["energy benefit %"])
            for r in csv.DictReader(fh)
            if r["energy benefit %"] not in ("", "n/a")
        }


def main(a_path: str, b_path: str) -> None:
    a, b = benefits(a_path), benefits(b_path)
    names = sorted(set(a) & set(b))
    x, y = np.array([a[n] for n in names]), np.array([b[n] for n in names])
    runs = [n.split("_epoch")[0] for n in names]
    rho = rank_correlation(x, y)
    draws = hierarchical_draws(lambda m, _u: rank_correlation(x[m], y[m]), runs, 1, 2000, seed=0)
    lo, hi = percentile_interval(draws)
    print(
        f"{len(names)} checkpoints of {len(set(runs))} runs: Spearman {rho:+.3f} "
        f"[{lo:+.2f}, {hi:+.2f}] (95 %, runs and checkpoints within runs resampled)"
    )
    print(
        f"mean energy benefit: {x.mean():.1f} % ({a_path}), {y.mean():.1f} % ({b_path}); "
        f"mean difference {np.mean(y - x):+.1f} points"
    )


if __name__ == "__main__":
    main(*sys.argv[1:3])
