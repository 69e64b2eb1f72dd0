import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from planning import DragModel, PlanningError, current_field, path_cost, plan, sample_starts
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
    np.testing.assert_allclose(light.costs, plan(v, solid, (0, 0, 0), [(15, 15, 15)], 1.0, queue="heap").costs, rtol=1e-12)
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


def test_bucket_pool_overflow_is_detected_and_retried():
    """A bucket queue whose chunk pool or drain buffer is too small says so, and the search
    retries with larger ones to the heap's exact costs."""
    from planning import kernels
    from planning.exact import reverse_search, choose_queue
    from planning.search import DragModel, _prepare

    rng = np.random.default_rng(3)
    v, solid, goal, starts = random_case(rng, 40)
    drag = DragModel()
    _, _, _, _, grid, force, blocked, lengths, g, targets, _ = _prepare(v, solid, goal, starts, 1.0, drag)
    delta, n_buckets, light_force = choose_queue(force[blocked == 0], lengths, v.shape, force=True)
    assert n_buckets & (n_buckets - 1) == 0, "the bucket count is a power of two (masked slots)"
    vel = grid.pad(np.where(solid, 0, v), 0.0)
    plain = (np.zeros(grid.padded[0]), int(grid.strides[0]), np.rint(grid.offsets / grid.strides[0]).astype(np.int64), light_force)
    *_, status = kernels.reverse_buckets(vel, drag.factor, blocked, grid.offsets, lengths, g, targets, delta, n_buckets, n_buckets + 1, 4, int(grid.strides[1]), force.size, *plain)
    assert status == 1, "a pool of one spare 4-entry chunk cannot hold a 40^3 search's front"
    *_, status = kernels.reverse_buckets(vel, drag.factor, blocked, grid.offsets, lengths, g, targets, delta, n_buckets, 1000, 4096, int(grid.strides[1]), 8, *plain)
    assert status == 2, "a bucket of a 40^3 search holds more than 8 entries"
    heap, *_ = reverse_search(grid, v, solid, drag, force, blocked, lengths, g, targets, "heap")
    dist, _, expanded, used = reverse_search(grid, v, solid, drag, force, blocked, lengths, g, targets, "buckets", n_chunks=n_buckets + 1, chunk=4, scratch=8)
    assert used == "buckets" and expanded > 0
    np.testing.assert_allclose(dist[targets], heap[targets], rtol=1e-12)
    both = np.isfinite(dist) & np.isfinite(heap)  # each stops once every target is settled
    assert both.sum() > 0.3 * np.isfinite(heap).sum()
    np.testing.assert_allclose(dist[both], heap[both], rtol=1e-12)
    np.testing.assert_allclose(dist[both], heap[both], rtol=1e-12)


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.float16])
def test_bucket_search_computes_the_drag_bit_for_bit(dtype):
    """The bucket search derives the drag from the field in its own dtype, as DragModel.force
    does: the same costs to the last bit as the heap on the precomputed float64 force, and the
    caller's field is left as it was (targets are marked by sign inside the search)."""
    rng = np.random.default_rng(5)
    v, solid, goal, starts = random_case(rng, 20)
    v = rng.uniform(1.0, 2.5, v.shape).astype(dtype)
    before = v.copy()
    b = plan(v, solid, goal, starts, 0.7, queue="buckets")
    h = plan(v, solid, goal, starts, 0.7, queue="heap")
    np.testing.assert_array_equal(b.costs, h.costs)
    np.testing.assert_array_equal(v, before)


@pytest.mark.parametrize("seed", range(4))
def test_uniform_fields_reuse_one_unit_search(seed):
    """A uniform field (the current planner's) is solved from the unit field's cached search:
    the same paths, random tie-breaks included, and the same costs as a fresh search."""
    from planning import exact as search  # the unit-field cache lives beside the exact search

    rng = np.random.default_rng(seed)
    _, solid, goal, starts = random_case(rng, int(rng.integers(10, 22)))
    search._UNIT_SEARCHES.clear()
    for value in (0.7, 1.9):
        v = np.where(solid, 0.0, value).astype(np.float32)
        reused = plan(v, solid, goal, starts, 1.3, tie_break_seeds=[3, 4])
        fresh = plan(v, solid, goal, starts, 1.3, tie_break_seeds=[3, 4], reuse_uniform=False)
        np.testing.assert_allclose(reused.costs, fresh.costs, rtol=1e-12)
        for a, b in zip(reused.paths + sum(reused.tie_break_paths, []), fresh.paths + sum(fresh.tie_break_paths, [])):
            np.testing.assert_array_equal(a, b)
        check_paths(reused, v, solid, goal, starts, 1.3)
    assert len(search._UNIT_SEARCHES) == 1, "both values shared one search of this geometry"
    v[tuple(goal)] = 0.8  # no longer uniform (every path enters the goal): searched afresh
    assert plan(v, solid, goal, starts, 1.3).costs[0] != pytest.approx(reused.costs[0])
    assert len(search._UNIT_SEARCHES) == 1


@pytest.mark.parametrize("field", ["smooth", "quantised", "uniform", "two_faces"])
def test_the_plane_bound_changes_nothing_but_the_nodes_settled(field, monkeypatch):
    """A* on the x-plane bound (the bucket search's default) against the plain search, starts on
    the far face as the benchmark's: the same costs, the same geometric and random tie-broken
    paths (uniform and quantised fields tie everywhere), and fewer nodes settled."""
    from planning import exact

    rng = np.random.default_rng(11)
    R = 40
    x, y, z = np.meshgrid(*(np.linspace(-1, 1, R),) * 3, indexing="ij")
    v = 1.5 - 0.9 * np.exp(-((y - 0.3 * x) ** 2 + z**2) / 0.1) + 0.2 * np.sin(3 * x)  # a deflected wake
    if field == "quantised":
        v = np.round(v * 4) / 4
    if field == "uniform":
        v = np.full_like(v, 1.3)
    solid = np.zeros((R, R, R), bool)
    solid[14:18, 18:22, 18:22] = True
    goal = (13, 20, 20)
    starts = np.column_stack([np.full(12, R - 1), rng.integers(0, R, 12), rng.integers(0, R, 12)])
    if field == "two_faces":
        starts[:4, 0] = 0
    kw = dict(tie_break="geometric", tie_break_seeds=(1, 2), reuse_uniform=False)
    monkeypatch.setattr(exact, "PLANE_BOUND_WEIGHT", 0.0)
    plain = plan(v, solid, goal, starts, 1.0, **kw)
    monkeypatch.setattr(exact, "PLANE_BOUND_WEIGHT", 0.9)
    bound = plan(v, solid, goal, starts, 1.0, **kw)
    assert plain.queue == bound.queue == "buckets"
    np.testing.assert_allclose(bound.costs, plain.costs, rtol=1e-12)
    for a, b in zip(bound.paths, plain.paths):
        np.testing.assert_array_equal(a, b)
    for sa, sb in zip(bound.tie_break_paths, plain.tie_break_paths):
        for a, b in zip(sa, sb):
            np.testing.assert_array_equal(a, b)
    assert bound.expanded < plain.expanded  # how many fewer depends on the field: benchmarks/planner.py


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_light_voxels_keep_the_bucket_search_exact(seed):
    """A predicted field's few still or near-still voxels (drag 0 included) and fast outliers:
    the bucket queue takes them as light voxels instead of falling back to the heap, and gives
    the heap's costs and the same tie-broken paths; still pockets on the routes make the
    within-bucket relaxation happen."""
    rng = np.random.default_rng(seed)
    R = 32
    x, y, z = np.meshgrid(*(np.linspace(-1, 1, R),) * 3, indexing="ij")
    v = 1.5 - 0.9 * np.exp(-((y - 0.3 * x) ** 2 + z**2) / 0.1)
    v = np.round(v * 8) / 8  # exact ties everywhere
    solid = np.zeros((R, R, R), bool)
    solid[10:13, 14:18, 14:18] = True
    goal = (9, 16, 16)
    for _ in range(5):  # still pockets next to the goal and along the wake
        c = rng.integers([8, 12, 12], [24, 20, 20])
        v[c[0] : c[0] + 2, c[1] : c[1] + 2, c[2]] = rng.choice([0.0, 1e-3, 0.02])
    v[0, :2, :2] = 0.0  # the corner artefact of the shipped model
    v[20, 5, 5] = 8.0  # and a fast outlier
    solid[goal] = False
    starts = np.column_stack([np.full(10, R - 1), rng.integers(0, R, 10), rng.integers(0, R, 10)])
    kw = dict(tie_break="geometric", tie_break_seeds=(4,))
    buckets = plan(v, solid, goal, starts, 1.0, **kw)
    heap = plan(v, solid, goal, starts, 1.0, queue="heap", **kw)
    assert buckets.queue == "buckets"
    np.testing.assert_allclose(buckets.costs, heap.costs, rtol=1e-12)
    for a, b in zip(buckets.paths, heap.paths):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(buckets.tie_break_paths[0], heap.tie_break_paths[0]):
        np.testing.assert_array_equal(a, b)


def test_mostly_light_voxels_forced_onto_buckets_still_give_every_final_cost():
    """With a 60 m/s outlier nearly every voxel is light and the buckets are wide: nodes settled
    early in a bucket are improved again within it. Every node the search settles has the heap's
    cost (without the re-opening some were 9-29 % too high, measured), and the paths agree."""
    from planning.exact import reverse_search
    from planning.search import DragModel, _prepare

    rng = np.random.default_rng(0)
    R = 32
    x, y, z = np.meshgrid(*(np.linspace(-1, 1, R),) * 3, indexing="ij")
    v = np.round((1.5 - 0.9 * np.exp(-((y - 0.3 * x) ** 2 + z**2) / 0.1)) * 8) / 8
    v[0, :2, :2] = 0.0
    v[20, 5, 5] = 60.0
    solid = np.zeros((R, R, R), bool)
    solid[10:13, 14:18, 14:18] = True
    goal = (9, 16, 16)
    starts = np.column_stack([np.full(10, R - 1), rng.integers(0, R, 10), rng.integers(0, R, 10)])
    drag = DragModel()
    _, s, _, _, grid, force, blocked, lengths, g, targets, _ = _prepare(v, solid, goal, starts, 1.0, drag)
    heap, *_ = reverse_search(grid, v, s, drag, force, blocked, lengths, g, targets, "heap")
    dist, _, _, used = reverse_search(grid, v, s, drag, force, blocked, lengths, g, targets, "buckets")
    assert used == "buckets"
    both = np.isfinite(dist) & np.isfinite(heap)
    assert both.sum() > 0.5 * np.isfinite(heap).sum()
    np.testing.assert_allclose(dist[both], heap[both], rtol=1e-12)
    a = plan(v, solid, goal, starts, 1.0, queue="buckets")
    b = plan(v, solid, goal, starts, 1.0, queue="heap")
    for p, q in zip(a.paths, b.paths):
        np.testing.assert_array_equal(p, q)


def test_free_force_stats_are_numpys_masked_reductions():
    """The one-pass statistics the queue choice, the plane bound and the uniform test share
    equal the masked numpy reductions they replace, empty planes included."""
    from planning import kernels

    rng = np.random.default_rng(5)
    force = rng.random(6 * 50)
    blocked = (rng.random(300) < 0.3).astype(np.uint8)
    blocked[50:100] = 1  # plane 1 has no traversable node
    fmin, fmax, n, pmin = kernels.free_force_stats(force, blocked, 50)
    free = force[blocked == 0]
    assert (fmin, fmax, n) == (free.min(), free.max(), free.size)
    assert np.array_equal(pmin, np.where(blocked == 0, force, np.inf).reshape(6, -1).min(axis=1))
    assert np.isinf(pmin[1])
    assert kernels.count_free_below(force, blocked, 0.5) == np.count_nonzero(free < 0.5)


def test_search_keeps_its_tree_only_where_a_path_needs_it(monkeypatch):
    """The geometric tie-break reads its paths off the costs: the bucket search keeps no tree.
    Where a still voxel lies on the optimal route (its drag 0 leaves no strictly falling tight
    edge into it), the path falls back to the search's tree: the same search runs once more and
    keeps it, and the path still reaches the goal at the heap's cost."""
    from planning import kernels

    calls = []
    shipped = kernels.reverse_buckets

    def spy(*args):
        calls.append(args[-1])
        return shipped(*args)

    monkeypatch.setattr(kernels, "reverse_buckets", spy)
    R = 16
    v = np.full((R, R, R), 2.0)
    v[3:7, 4, 4] = 2.5
    solid = np.zeros((R, R, R), bool)
    goal, start = (2, 4, 4), (12, 4, 4)
    plain = plan(v, solid, goal, [start], 1.0)
    assert calls == [False] and plain.queue == "buckets"
    v[5:9, 4, 4] = 0.0  # still water straight between start and goal
    calls.clear()
    still = plan(v, solid, goal, [start], 1.0)
    heap = plan(v, solid, goal, [start], 1.0, queue="heap")
    assert still.queue == "buckets" and calls == [False, True]
    np.testing.assert_allclose(still.costs, heap.costs, rtol=1e-12)
    path = still.paths[0]
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    assert {(x, 4, 4) for x in range(5, 9)} <= {tuple(p) for p in path}
    calls.clear()
    plan(v, solid, goal, [start], 1.0, tie_break="parent")
    assert calls == [True]


def test_many_thin_buckets_take_small_chunks_and_the_heaps_costs():
    """A fast outlier makes tens of thousands of thin buckets: their pool's chunks shrink to 64
    entries (a few entries each would otherwise hold 4096), with the heap's costs and paths."""
    from planning.exact import PLANE_BOUND_WEIGHT, bucket_chunk, choose_queue
    from planning.search import DragModel, _prepare

    assert bucket_chunk(128) == bucket_chunk(256) == 4096 and bucket_chunk(8192) == 128 and bucket_chunk(65536) == 64
    rng = np.random.default_rng(7)
    R = 24
    v = 1.0 + 0.5 * rng.random((R, R, R))
    v[3, 3, 3] = 12.0  # the outlier: a drag range of 144
    v[20, 2, 2] = 0.0
    solid = np.zeros((R, R, R), bool)
    goal = (6, 12, 12)
    starts = np.column_stack([np.full(8, R - 1), rng.integers(0, R, 8), rng.integers(0, R, 8)])
    drag = DragModel()
    _, _, _, _, grid, force, blocked, lengths, *_ = _prepare(v, solid, goal, starts, 1.0, drag)
    n_buckets = choose_queue(force[blocked == 0], lengths, v.shape, bound_weight=PLANE_BOUND_WEIGHT)[1]
    assert bucket_chunk(n_buckets) <= 256
    a = plan(v, solid, goal, starts, 1.0)
    b = plan(v, solid, goal, starts, 1.0, queue="heap")
    assert a.queue == "buckets"
    np.testing.assert_allclose(a.costs, b.costs, rtol=1e-12)
    for p, q in zip(a.paths, b.paths):
        np.testing.assert_array_equal(p, q)
