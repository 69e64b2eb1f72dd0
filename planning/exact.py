"""The exact method's search and path extraction (``plan(method="exact")``): the reverse search
on the queue :func:`choose_queue` picks, the unit-field search shared by uniform fields, and the
tie-broken optimal paths read off the cost-to-go. Padded flat arrays as ``planning.search``
builds them (``PaddedGrid``, ``_prepare``).
"""

from __future__ import annotations

import numpy as np

from . import kernels
from .errors import PlanningError

TIE_REL_TOL = 1e-12  # relative cost slack within which two lattice paths count as equal
# The bucket search's A* bound is this fraction of the x-plane bound (:func:`plane_heuristic`):
# the rest keeps every reduced edge cost at least (1 - weight) x the smallest edge cost, the
# bucket width. 0 is the plain search (benchmarks time both).
PLANE_BOUND_WEIGHT = 0.9
LIGHT_FRACTION = 1e-3  # the bucket queue while at most this share of the voxels are light (choose_queue)


def uniform_value(v: np.ndarray, s: np.ndarray) -> float | None:
    """The velocity (m/s) shared by every traversable voxel, or None when they differ or it is 0."""
    free = v[~s]
    if free.size == 0:
        return None
    lo, hi = free.min(), free.max()
    return float(lo) if lo == hi and lo > 0 else None


_UNIT_SEARCHES: dict = {}  # (solid digest, goal, voxel_m, drag) -> the unit field's full search


def unit_search(grid, solid, goal, voxel_m, drag):
    """The reverse search of the unit-velocity field over every node (no early exit), cached for
    the process (the two newest geometries): (force, dist, parent, expanded, queue)."""
    import hashlib

    key = (
        hashlib.sha1(np.packbits(solid).tobytes()).hexdigest(),
        solid.shape,
        tuple(goal),
        voxel_m,
        float(drag.factor),
    )
    hit = _UNIT_SEARCHES.get(key)
    if hit is None:
        unit = np.where(solid, 0.0, 1.0)
        force = grid.pad(drag.force(unit), 0.0)
        blocked = grid.pad(solid.astype(np.uint8), np.uint8(1))
        lengths = grid.unit_lengths * voxel_m
        g = int(grid.flat(goal)[0])
        dist, parent, expanded, used = reverse_search(
            grid, unit, solid, drag, force, blocked, lengths, g, np.empty(0, np.int64), "auto"
        )
        hit = (force, dist, parent, expanded, used)
        while len(_UNIT_SEARCHES) >= 2:
            _UNIT_SEARCHES.pop(next(iter(_UNIT_SEARCHES)))
        _UNIT_SEARCHES[key] = hit
    return hit


def plane_heuristic(grid, lengths, targets, weight: float, plane_min: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A consistent lower bound on the reverse search's cost from a node to the nearest target,
    by x plane: (P0,) float64 over the padded planes, and the plane step (26,) of each
    neighbour offset.

    A reverse edge u -> w costs force[u] x length (the drag where the AUV arrives, forward). A
    route from a node in plane p < the lowest target plane x0 to a target crosses every plane
    boundary between, leaving each of planes p .. x0 - 1 once along an edge of length at least
    one voxel edge, so it costs at least the sum of their smallest traversable drag x that edge;
    likewise above the highest target plane; 0 between. For an edge u -> w the bound falls by at
    most force[u] x length, so it is consistent, and A* on it settles only nodes that can be on a
    target's optimal path (60 % of the grid at 128^3 for starts on the x = R-1 face, measured) with the
    same costs. ``weight`` scales it (:data:`PLANE_BOUND_WEIGHT`). ``plane_min``: the smallest
    traversable drag of every padded plane (+inf where none; :func:`planning.kernels.free_force_stats`)."""
    P0 = grid.padded[0]
    dplane = np.rint(grid.offsets / grid.strides[0]).astype(np.int64)
    hplane = np.zeros(P0)
    if weight <= 0 or targets.size == 0:
        return hplane, dplane
    step = np.where(np.isfinite(plane_min), plane_min, 0.0) * float(lengths.min())
    tplanes = np.asarray(targets, np.int64) // int(grid.strides[0])
    lo, hi = int(tplanes.min()), int(tplanes.max())
    hplane[:lo] = np.cumsum(step[:lo][::-1])[::-1]
    hplane[hi + 1 :] = np.cumsum(step[hi + 1 :])
    return weight * hplane, dplane


def bucket_chunk(n_buckets: int) -> int:
    """Entries per chunk of the bucket queue's pool: :data:`planning.kernels.BUCKET_CHUNK` for
    the few wide buckets of a smooth field, down to 64 for the tens of thousands of thin ones a
    predicted field's fast outliers ask for, whose few entries each would otherwise hold a chunk
    of 16 KB apiece (64^3 prediction: 0.75x the search time, 128^3: 0.90x, paired)."""
    return int(max(64, min(kernels.BUCKET_CHUNK, (1 << 20) // max(1, n_buckets))))


def reverse_search(
    grid,
    velocity,
    solid,
    drag,
    force,
    blocked,
    lengths,
    g,
    targets,
    queue,
    n_chunks=None,
    chunk=None,
    scratch=None,
    bound_weight=None,
    stats=None,
    want_parent=True,
):
    """The exact reverse search on the queue ``queue`` picks: (dist, parent, expanded, queue used);
    ``want_parent=False`` lets the bucket queue skip its search tree (``parent`` empty).
    velocity, solid: the unpadded (R0, R1, R2) field and mask; force, blocked: their padded flat
    forms (``_prepare``). The bucket queue runs A* on :func:`plane_heuristic` when there are
    targets (``bound_weight``: None for :data:`PLANE_BOUND_WEIGHT`, 0 for the plain search); with
    none it searches every node. ``stats``: :func:`planning.kernels.free_force_stats` of
    (force, blocked), when the caller has it."""
    weight = PLANE_BOUND_WEIGHT if bound_weight is None else float(bound_weight)
    if not 0 <= weight < 1:
        raise ValueError(f"bound_weight {weight}: expected a number in [0, 1)")
    weight = weight if len(targets) else 0.0
    if stats is None and queue != "heap":
        stats = kernels.free_force_stats(force, blocked, int(grid.strides[0]))
    buckets = None
    if queue != "heap":
        fmin, fmax, n_free, plane_min = stats
        buckets = _queue_from_stats(
            fmin,
            fmax,
            n_free,
            lambda floor: kernels.count_free_below(force, blocked, floor),
            lengths,
            velocity.shape,
            queue == "buckets",
            weight,
        )
    if buckets is not None and len(targets) and not (force[targets] > 0).all():
        if queue == "buckets":
            raise PlanningError(
                "queue: 'buckets' needs positive velocity at every start (they are marked by its sign); use 'heap'"
            )
        buckets = None
    if buckets is None:
        dist, parent, expanded = kernels.reverse_dijkstra(force, blocked, grid.offsets, lengths, g, targets)
        return dist, parent, expanded, "heap"
    delta, n_buckets, light_force = buckets
    hplane, dplane = plane_heuristic(grid, lengths, targets, weight, plane_min)
    # the bucket search computes the drag from the field in its own float dtype (the same bits
    # as DragModel.force) and marks targets by sign, so it gets its own padded copy
    dtype = velocity.dtype if velocity.dtype in (np.float32, np.float64) else np.float64
    padded = np.zeros(grid.padded, dtype)
    inner = padded[1:-1, 1:-1, 1:-1]
    inner[...] = velocity
    inner[solid] = 0
    vel = padded.ravel()
    chunk = chunk or bucket_chunk(n_buckets)
    # a chunk for every bucket and an eighth of the nodes more; doubled in the rare case it runs out
    n_chunks = n_chunks or n_buckets + 64 + force.shape[0] // (8 * chunk)
    scratch = scratch or force.shape[0]  # a bucket holds a thin shell of the grid, far fewer
    while True:
        dist, parent, expanded, status = kernels.reverse_buckets(
            vel,
            float(drag.factor),
            blocked,
            grid.offsets,
            lengths,
            g,
            targets,
            delta,
            n_buckets,
            n_chunks,
            chunk,
            int(grid.strides[1]),
            scratch,
            hplane,
            int(grid.strides[0]),
            dplane,
            light_force,
            want_parent,
        )
        if status == 0:
            return dist, parent, expanded, "buckets"
        if status == 1:
            n_chunks *= 2
        else:
            scratch *= 2


def extract_paths(
    grid, dist, parent, force, blocked, lengths, targets, g, tie_break, tie_seed, seeds, max_len
) -> tuple[list[np.ndarray], list[list[np.ndarray]]]:
    """The chosen path of every start under ``tie_break``, and one random optimal path of every
    start per seed of ``seeds``: (K paths, [K paths per seed]). Each start's tight DAG is built
    once for all of its weightings (``kernels.tie_break_paths``). ``parent``: the search's tree
    (P,) int32, or a callable that returns it, called only where a path needs it."""
    tree = parent if not callable(parent) else None

    def search_path(t):
        nonlocal tree
        if tree is None:
            tree = parent()
        return grid.unflat(kernels.follow(tree, int(t), g, max_len))

    P = dist.shape[0]
    seeds = list(seeds)
    random_seeds = ([tie_seed] if tie_break == "random" else []) + [int(s) for s in seeds]
    rand_ws = np.empty((len(random_seeds), P)) if random_seeds else np.empty((0, P))
    for i, seed in enumerate(random_seeds):
        rand_ws[i] = np.random.default_rng(seed).random(P)
    geometric = tie_break == "geometric"
    stamp = np.zeros(P, np.int32)
    stack, nodes = np.empty(P, np.int64), np.empty(P, np.int64)
    local = np.empty(P, np.int32)
    main: list[np.ndarray] = []
    spread: list[list[np.ndarray]] = [[] for _ in seeds]
    for n, t in enumerate(targets):
        fallback = None
        paths = []
        pieces: list = []
        if geometric or random_seeds:
            coords, lens, reached = kernels.tie_break_paths(
                dist,
                force,
                blocked,
                grid.offsets,
                lengths,
                int(t),
                g,
                grid.strides,
                rand_ws,
                geometric,
                TIE_REL_TOL,
                stamp,
                n + 1,
                stack,
                nodes,
                local,
            )
            pieces = list(zip(np.split(coords, np.cumsum(lens)[:-1]), reached))
        for piece, ok in pieces:
            if not ok:  # zero-drag voxels broke the tight DAG: keep the search's own path
                fallback = fallback if fallback is not None else search_path(t)
                piece = fallback
            paths.append(piece)
        if tie_break == "parent":
            paths.insert(0, search_path(t))
        main.append(paths[0])
        for i in range(len(seeds)):
            spread[i].append(paths[1 + i])
    return main, spread


def choose_queue(
    free_force: np.ndarray, lengths: np.ndarray, shape, force: bool = False, bound_weight: float = 0.0
) -> tuple[float, int, float] | None:
    """Bucket width, bucket count and light-node drag for the exact search's bucket queue, or
    None for the heap.

    Buckets are exact for any field (see ``kernels.reverse_buckets``) but scan up to (largest
    path cost / bucket width) slots, about 3 R x max(F_D) / (the width's drag). The width's drag
    is the smallest drag, raised where needed to max(F_D) x 3 R / (node count) so that the scan
    stays under the node count; voxels below it (stagnation cells of a predicted field, drag 0
    included) are *light* and relaxed again within their bucket. While under
    :data:`LIGHT_FRACTION` of the voxels are light the buckets are used, the 8-ary heap
    otherwise (``force=True`` takes the buckets regardless). With the A* bound at
    ``bound_weight`` (:func:`plane_heuristic`) the reduced edge costs reach down to (1 - weight)
    x the smallest non-light edge cost and up to (1 + weight) x the largest: the width and count
    follow (the budget stays the plain search's: the bound only removes nodes).
    """
    free_force = np.asarray(free_force, np.float64)
    fmin, fmax = (float(free_force.min()), float(free_force.max())) if free_force.size else (np.inf, -np.inf)
    return _queue_from_stats(
        fmin,
        fmax,
        free_force.size,
        lambda floor: int(np.count_nonzero(free_force < floor)),
        lengths,
        shape,
        force,
        bound_weight,
    )


def _queue_from_stats(
    fmin: float, fmax: float, n_free: int, count_below, lengths: np.ndarray, shape, force: bool, bound_weight: float
) -> tuple[float, int, float] | None:
    """:func:`choose_queue` from the free drag's smallest and largest value (N), the free voxel
    count and ``count_below(floor)``, the number of free voxels under a drag (called only when
    some are)."""
    fmax = float(fmax)
    if not fmax > 0:
        if force:
            raise PlanningError("queue: 'buckets' needs positive velocity somewhere in the field; use 'heap'")
        return None
    floor = fmax * 3 * max(shape) / float(np.prod(shape))
    fmin = float(fmin)
    light_force = 0.0
    if fmin < floor:
        light_force = floor
        if not force and count_below(floor) > LIGHT_FRACTION * n_free:
            return None
        fmin = floor
    delta = (
        fmin * float(lengths.min()) * (1.0 - 1e-9) * (1.0 - bound_weight)
    )  # margin keeps rounding out of bucket edges
    needed = int(np.ceil(fmax * float(lengths.max()) * (1.0 + bound_weight) / delta)) + 2
    return delta, 1 << (needed - 1).bit_length(), light_force  # a power of two: the slot is a mask, not a division
