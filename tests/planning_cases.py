"""Random planning cases and the independent checks the planner tests share."""

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from planning import DragModel, path_cost
from planning.reference import csgraph

DRAG = DragModel()


def reference_costs(velocity, solid, goal, starts, voxel_m):
    """Independent reference: scipy csgraph Dijkstra on the forward graph, one source per start."""
    shape = velocity.shape
    G = csgraph(velocity, solid, voxel_m, DRAG)
    src = np.ravel_multi_index(np.asarray(starts).T, shape)
    d = dijkstra(G, indices=src)
    return d[np.arange(len(src)), np.ravel_multi_index(goal, shape)]


def random_case(rng, R):
    v = rng.uniform(0.2, 3.0, (R, R, R))
    solid = np.zeros((R, R, R), bool)
    for _ in range(rng.integers(1, 4)):
        lo = rng.integers(1, R - 3, 3)
        hi = lo + rng.integers(1, max(2, R // 3), 3)
        solid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = True
    free = np.argwhere(~solid)
    goal = tuple(free[rng.integers(len(free))])
    starts = free[rng.choice(len(free), size=6, replace=False)]
    return v, solid, goal, starts


def check_paths(result, v, solid, goal, starts, voxel_m):
    for p, s, c in zip(result.paths, starts, result.costs):
        assert tuple(p[0]) == tuple(s) and tuple(p[-1]) == tuple(goal)
        step = np.abs(np.diff(p, axis=0))
        assert step.max() <= 1 and (step.sum(1) > 0).all(), "not 26-connected"
        assert not solid[p[:, 0], p[:, 1], p[:, 2]].any(), "path through a solid voxel"
        assert path_cost(p, v, voxel_m) == pytest.approx(c, rel=1e-12)
