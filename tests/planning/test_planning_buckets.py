"""The bucket search and its bounds: exact costs, the drag bit for bit, pool overflow, chunking."""

import numpy as np
import pytest

from planning import plan
from tests.planning_cases import check_paths, random_case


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
    plain = (
        np.zeros(grid.padded[0]),
        int(grid.strides[0]),
        np.rint(grid.offsets / grid.strides[0]).astype(np.int64),
        light_force,
    )
    *_, status = kernels.reverse_buckets(
        vel,
        drag.factor,
        blocked,
        grid.offsets,
        lengths,
        g,
        targets,
        delta,
        n_buckets,
        n_buckets + 1,
        4,
        int(grid.strides[1]),
        force.size,
        *plain,
    )
    assert status == 1, "a pool of one spare 4-entry chunk cannot hold a 40^3 search's front"
    *_, status = kernels.reverse_buckets(
        vel,
        drag.factor,
        blocked,
        grid.offsets,
        lengths,
        g,
        targets,
        delta,
        n_buckets,
        1000,
        4096,
        int(grid.strides[1]),
        8,
        *plain,
    )
    assert status == 2, "a bucket of a 40^3 search holds more than 8 entries"
    heap, *_ = reverse_search(grid, v, solid, drag, force, blocked, lengths, g, targets, "heap")
    dist, _, expanded, used = reverse_search(
        grid, v, solid, drag, force, blocked, lengths, g, targets, "buckets", n_chunks=n_buckets + 1, chunk=4, scratch=8
    )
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
