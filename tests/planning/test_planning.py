"""The exact planner against an independent Dijkstra, and its behaviour on known cases."""

import numpy as np
import pytest

from planning import PlanningError, current_field, path_cost, plan, sample_starts
from tests.planning_cases import DRAG, check_paths, random_case, reference_costs


@pytest.mark.parametrize("queue", ["heap", "buckets"])
@pytest.mark.parametrize("seed", range(6))
def test_exact_matches_scipy_reference(seed, queue):
    rng = np.random.default_rng(seed)
    R = int(rng.integers(8, 25))
    v, solid, goal, starts = random_case(rng, R)
    ref = reference_costs(v, solid, goal, starts, 1.7)
    assert np.isfinite(ref).all()  # solid boxes never enclose a cavity under 26-connectivity here
    r = plan(v, solid, goal, starts, 1.7, queue=queue)
    assert r.queue == queue
    np.testing.assert_allclose(r.costs, ref, rtol=1e-9)
    check_paths(r, v, solid, goal, starts, 1.7)
    ra = plan(v, solid, goal, starts, 1.7, method="astar", heuristic="admissible")
    np.testing.assert_allclose(ra.costs, ref, rtol=1e-9)
    check_paths(ra, v, solid, goal, starts, 1.7)


def test_paper_heuristic_never_beats_exact_and_can_lose():
    rng = np.random.default_rng(7)
    gaps = []
    for _ in range(4):
        v, solid, goal, starts = random_case(rng, 20)
        v = np.where(rng.random(v.shape) < 0.2, 0.05, v)  # cheap corridors make mean >> min
        exact = plan(v, solid, goal, starts, 1.0)
        paper = plan(v, solid, goal, starts, 1.0, method="astar", heuristic="paper_mean")
        assert (paper.costs >= exact.costs * (1 - 1e-12)).all()
        gaps.append(paper.costs / exact.costs - 1)
    assert np.max(gaps) > 1e-6, "the inadmissible heuristic should lose somewhere on these fields"


@pytest.mark.parametrize("queue", ["heap", "buckets"])
def test_deterministic(queue):
    rng = np.random.default_rng(3)
    v, solid, goal, starts = random_case(rng, 16)
    a = plan(v, solid, goal, starts, 1.0, queue=queue)
    b = plan(v, solid, goal, starts, 1.0, queue=queue)
    assert all(np.array_equal(p, q) for p, q in zip(a.paths, b.paths))


def test_auto_queue_choice():
    R = 16
    solid = np.zeros((R, R, R), bool)
    narrow = plan(np.full((R, R, R), 2.0), solid, (0, 0, 0), [(15, 15, 15)], 1.0)
    assert narrow.queue == "buckets"
    v = np.full((R, R, R), 2.0)
    v[8, 8, 8] = 0.0  # zero drag: one light voxel, relaxed again within its bucket
    light = plan(v, solid, (0, 0, 0), [(15, 15, 15)], 1.0)
    assert light.queue == "buckets"
    np.testing.assert_allclose(
        light.costs, plan(v, solid, (0, 0, 0), [(15, 15, 15)], 1.0, queue="heap").costs, rtol=1e-12
    )
    v[:2] = 0.01  # an eighth of the grid near-still: too many light voxels for the buckets
    assert plan(v, solid, (0, 0, 0), [(15, 15, 15)], 1.0).queue == "heap"
    v[15, 15, 15] = 0.0  # a still start cannot be marked by its velocity's sign
    with pytest.raises(PlanningError, match="buckets"):
        plan(v, solid, (0, 0, 0), [(15, 15, 15)], 1.0, queue="buckets")
    with pytest.raises(PlanningError, match="buckets"):
        plan(np.zeros((R, R, R)), solid, (0, 0, 0), [(15, 15, 15)], 1.0, queue="buckets")


@pytest.mark.parametrize("queue", ["heap", "buckets"])
def test_uniform_field_gives_shortest_path(queue):
    R = 16
    v = np.full((R, R, R), 1.5)
    solid = np.zeros((R, R, R), bool)
    goal, start = (2, 3, 4), (15, 9, 6)
    r = plan(v, solid, goal, [start], 2.0, queue=queue)
    d = np.sort(np.abs(np.subtract(start, goal)))
    # shortest 26-connected length: diagonal moves first, then face-diagonal, then straight
    shortest = (d[0] * np.sqrt(3) + (d[1] - d[0]) * np.sqrt(2) + (d[2] - d[1])) * 2.0
    length = np.sqrt((np.diff(r.paths[0], axis=0) ** 2).sum(1)).sum() * 2.0
    assert length == pytest.approx(shortest, rel=1e-12)
    assert r.costs[0] == pytest.approx(DRAG.force(1.5) * shortest, rel=1e-12)


def test_detour_around_fast_band():
    # a fast slab between start and goal with a slow gap: the optimum goes through the gap
    R = 20
    v = np.ones((R, R, R))
    v[10, :, :] = 5.0
    v[10, 0:3, 0:3] = 0.5
    solid = np.zeros((R, R, R), bool)
    r = plan(v, solid, (2, 10, 10), [(18, 10, 10)], 1.0)
    crossing = r.paths[0][r.paths[0][:, 0] == 10]
    assert (crossing[:, 1] < 3).all() and (crossing[:, 2] < 3).all()


def test_unreachable_start():
    R = 10
    v = np.ones((R, R, R))
    solid = np.zeros((R, R, R), bool)
    solid[4, :, :] = True
    with pytest.raises(PlanningError, match=r"1 start\(s\) cannot reach the goal: starts\[1\]=\(8, 1, 1\)"):
        plan(v, solid, (1, 1, 1), [(2, 2, 2), (8, 1, 1)], 1.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(goal=(10, 0, 0)), r"goal: \(10, 0, 0\) is outside"),
        (dict(goal=(5, 5, 5)), r"goal: \(5, 5, 5\) is a solid"),
        (dict(starts=[(5, 5, 5)]), r"starts\[0\]: \(5, 5, 5\) is a solid"),
        (dict(starts=[(0, -1, 0)]), r"starts\[0\].*outside"),
        (dict(solid=np.zeros((10, 10, 9), bool)), r"solid: expected shape"),
        (dict(velocity=-np.ones((10, 10, 10))), r"velocity: expected magnitudes >= 0"),
        (dict(velocity=np.full((10, 10, 10), np.nan)), r"velocity: expected finite"),
        (dict(velocity=np.full((10, 10, 10), np.inf)), r"velocity: expected finite"),
        (dict(method="bfs"), r"method"),
        (dict(voxel_m=0.0), r"voxel_m"),
    ],
)
def test_bad_input(kwargs, match):
    R = 10
    solid = np.zeros((R, R, R), bool)
    solid[5, 5, 5] = True
    args = dict(velocity=np.ones((R, R, R)), solid=solid, goal=(0, 0, 0), starts=[(9, 9, 9)], voxel_m=1.0)
    args.update(kwargs)
    with pytest.raises(PlanningError, match=match):
        plan(**args)


def test_current_field_and_starts():
    rng = np.random.default_rng(0)
    v = rng.uniform(1, 2, (12, 12, 12)).astype(np.float32)
    solid = np.zeros_like(v, bool)
    solid[11, 0:6, :] = True
    c = current_field(v, solid)
    assert np.allclose(c[~solid], v[~solid].mean()) and (c[solid] == 0).all()
    a, b = sample_starts(solid, 36, seed=5), sample_starts(solid, 36, seed=5)
    assert np.array_equal(a, b) and len({tuple(p) for p in a}) == 36
    assert (a[:, 0] == 11).all() and not solid[a[:, 0], a[:, 1], a[:, 2]].any()
    assert not np.array_equal(a, sample_starts(solid, 36, seed=6))
    with pytest.raises(ValueError, match="fewer than"):
        sample_starts(solid, 200)


def test_tie_breaks_keep_the_optimum_and_the_geometric_one_hugs_the_line():
    from planning import tie_break_spread

    R = 20
    v = np.full((R, R, R), 1.5)
    solid = np.zeros((R, R, R), bool)
    goal, start = (2, 10, 3), (19, 4, 15)
    geo = plan(v, solid, goal, [start], 1.0, tie_break="geometric")
    par = plan(v, solid, goal, [start], 1.0, tie_break="parent")
    rnd = tie_break_spread(v, solid, goal, [start], 1.0, range(6))
    cost = lambda p: path_cost(p, v, 1.0)  # noqa: E731
    best = geo.costs[0]
    assert cost(geo.paths[0]) == pytest.approx(best, rel=1e-12) and cost(par.paths[0]) == pytest.approx(best, rel=1e-12)
    assert all(cost(r[0]) == pytest.approx(best, rel=1e-12) for r in rnd)
    assert len({tuple(map(tuple, r[0])) for r in rnd}) > 1  # ties exist and random choices differ

    a, d = np.array(start, float), np.array(goal, float) - np.array(start, float)

    def deviation(p):
        q = np.asarray(p, float) - a
        t = np.clip(q @ d / (d @ d), 0, 1)[:, None]
        return float(((q - t * d) ** 2).sum())

    assert deviation(geo.paths[0]) <= min(deviation(r[0]) for r in rnd) + 1e-9
    assert deviation(geo.paths[0]) <= deviation(par.paths[0])
    again = plan(v, solid, goal, [start], 1.0)
    assert np.array_equal(again.paths[0], geo.paths[0])  # deterministic, and the default
    with pytest.raises(PlanningError, match="tie_break"):
        plan(v, solid, goal, [start], 1.0, tie_break="luck")


def test_tie_break_paths_from_the_planning_search_equal_tie_break_spread():
    """One search serves the plan and its random tie-breaks: the same paths as searching again."""
    from planning import plan, tie_break_spread

    rng = np.random.default_rng(3)
    v = np.ones((14, 12, 10))
    v[4:9, 3:8, 2:6] = 1.0 + rng.uniform(0, 0.2, (5, 5, 4))
    solid = np.zeros(v.shape, bool)
    solid[6:8, 5:7, 0:4] = True
    starts = [(13, 1, 1), (13, 10, 8), (13, 6, 5)]
    r = plan(v, solid, (0, 6, 5), starts, 2.0, tie_break_seeds=[0, 1, 2])
    again = tie_break_spread(v, solid, (0, 6, 5), starts, 2.0, [0, 1, 2])
    assert len(r.tie_break_paths) == 3
    assert all(np.array_equal(a, b) for s1, s2 in zip(r.tie_break_paths, again) for a, b in zip(s1, s2))
    assert plan(v, solid, (0, 6, 5), starts, 2.0).tie_break_paths == []
