"""`cfd` is the exact optimum on the truth: no collision-free path of any row may cost less.

Checked per start on random grids (planners on other fields, the paper's A*, random waypoint
trajectories) and on the default dataset through the benchmark itself (shipped surrogates, the
paper's A*, the shipped path approximators). Scoring waypoints at their nearest voxels, as the
path-approximator rows once were, breaks it: a segment through the hull (v = 0) cost nothing.
"""

from pathlib import Path

import numpy as np
import pytest

from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.score.sources import CheckpointSource, PathNNSource
from planning import (
    FieldThresholds,
    current_field,
    path_metrics,
    plan,
    sample_starts,
    tie_break_spread,
    waypoint_path_metrics,
)
from surrogates.data.build import build_synthetic

pytestmark = pytest.mark.slow  # minutes on a 2-core CPU: runs in CI (make test), not in -m "not slow"

REL = 1e-9
ROOT = Path(__file__).resolve().parents[2]


def _random_case(rng, R):
    truth = rng.uniform(0.3, 3.0, (R, R, R))
    solid = np.zeros((R, R, R), bool)
    for _ in range(3):
        lo = rng.integers(1, R - 5, 3)
        solid[lo[0] : lo[0] + 4, lo[1] : lo[1] + 4, lo[2] : lo[2] + 4] = True
    solid[R - 1] = False
    goal = tuple(int(c) for c in np.argwhere(~solid)[rng.integers(0, (~solid[: R // 3]).sum())])
    truth[solid] = 0.0
    return truth, solid, goal


@pytest.mark.parametrize("seed", range(6))
def test_no_row_beats_cfd_on_random_grids(seed):
    rng = np.random.default_rng(seed)
    R = 14
    truth, solid, goal = _random_case(rng, R)
    starts = sample_starts(solid, 8, seed=seed)
    thr = FieldThresholds.of(truth, solid, 1.0)
    best = plan(truth, solid, goal, starts, 1.0)
    score = lambda p: path_metrics(p, truth, solid, 1.0, 1.0, thresholds=thr)  # noqa: E731
    assert np.allclose([score(p).energy_j for p in best.paths], best.costs, rtol=1e-12)
    rows = {
        "current": plan(current_field(truth, solid), solid, goal, starts, 1.0).paths,
        "surrogate": plan(truth * rng.uniform(0.5, 1.5, truth.shape), solid, goal, starts, 1.0).paths,
        "paper_astar": plan(truth, solid, goal, starts, 1.0, method="astar", heuristic="paper_mean").paths,
        "cfd_random_tie": tie_break_spread(truth, solid, goal, starts, 1.0, [seed])[0],
    }
    for name, paths in rows.items():
        for k, p in enumerate(paths):
            m = score(p)
            assert not m.collision
            assert m.energy_j >= best.costs[k] * (1 - REL), f"{name}, start {k}: {m.energy_j} < cfd {best.costs[k]}"
    # waypoint trajectories: noisy straight lines in metres, rasterised; through the hull they collide
    n_free = 0
    for k, s in enumerate(starts):
        for _ in range(5):
            t = np.linspace(0, 1, 40)[:, None]
            w = (s + 0.5) + t * (np.asarray(goal) - s) + np.sin(np.pi * t) * rng.normal(0, 3, 3)
            m = waypoint_path_metrics(w, truth, solid, (0, 0, 0), 1.0, 1.0, s, goal, thresholds=thr)
            if not m.collision:
                n_free += 1
                assert m.energy_j >= best.costs[k] * (1 - REL)
    assert n_free > 0


def test_no_row_beats_cfd_on_the_default_dataset(tmp_path):
    path = tmp_path / "synthetic_64.h5"
    build_synthetic(path, 64, "1.0:4.0:3.0", "0:45:45")
    settings = BenchmarkSettings(dataset=str(path), n_starts=36, paper_heuristic=True, tie_break_samples=2)
    ck = ROOT / "checkpoints"
    sources = [
        CheckpointSource(n, str(ck / "slice2d" / "model.ckpt"), str(ck / n / "model.ckpt"))
        for n in ("patchgan", "gan2d3d_sa")
    ]
    sources += [PathNNSource(n, str(ck / n / "model.ckpt")) for n in ("current_nn", "cfd_nn")]
    idx = [0, 1, 2, 3]
    run_benchmark(settings, sources, tmp_path / "cache", idx, progress=False)
    recs = load_records(settings, sources, tmp_path / "cache", idx)
    by = {(r.planner, r.index): r for r in recs}
    checked = 0
    for i in idx:
        cfd = by[("cfd", i)].energy_j
        assert np.allclose(cfd, by[("cfd", i)].planned_cost_j, rtol=1e-12)
        for r in recs:
            if r.index != i:
                continue
            e = r.energy_j
            free = ~r.collision
            assert (e[free] >= cfd[free] * (1 - REL)).all(), f"{r.planner} at condition {i} beats cfd"
            checked += int(free.sum())
            if r.planner == "current":
                tb = r.energy_j_tie_breaks
                assert (tb >= cfd * (1 - REL)).all()
    assert checked > 36 * 4 * 5
