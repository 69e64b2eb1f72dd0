"""The planner's bucket-queue kernel (Dinitz buckets with delta-stepping for light nodes) and the
statistics of the padded drag that choose between it and the heap (``planning.exact``)."""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.inf


BUCKET_CHUNK = 4096  # entries per chunk of the bucket queue's pool


@njit(cache=True)
def free_force_stats(force, blocked, plane):
    """One pass over the padded flat drag ``force`` (P,) N where ``blocked`` is 0: (smallest,
    largest, count, (P // plane,) smallest per x plane). Empty planes and an empty grid give
    +inf minima (and -inf as the largest). What :func:`planning.exact.choose_queue`, the plane
    bound and the uniform-field test each read, without a masked copy of the grid apiece."""
    P0 = force.shape[0] // plane
    pmin = np.full(P0, INF)
    fmin = INF
    fmax = -INF
    n = 0
    for p in range(P0):
        m = INF
        for i in range(p * plane, (p + 1) * plane):
            if blocked[i] == 0:
                f = force[i]
                if f < m:
                    m = f
                if f > fmax:
                    fmax = f
                n += 1
        pmin[p] = m
        if m < fmin:
            fmin = m
    return fmin, fmax, n, pmin


@njit(cache=True)
def count_free_below(force, blocked, floor):
    """How many unblocked nodes of ``force`` (P,) are below ``floor`` (N)."""
    n = 0
    for i in range(force.shape[0]):
        if blocked[i] == 0 and force[i] < floor:
            n += 1
    return n


@njit(cache=True)
def reverse_buckets(
    velocity,
    factor,
    blocked,
    offsets,
    lengths,
    goal,
    targets,
    delta,
    n_buckets,
    n_chunks,
    chunk,
    row,
    scratch_size,
    hplane,
    plane,
    dplane,
    light_force,
    want_parent=True,
):
    """The search of :func:`reverse_dijkstra` with a bucket queue in place of the heap.

    Dinitz's label-setting rule: with bucket width ``delta`` no larger than the smallest edge cost,
    every node in the lowest non-empty bucket already has its final cost (any cheaper route would
    pass through a queued node at least ``delta`` cheaper, in an earlier bucket, and those are
    empty), so a bucket is settled in any fixed order and the result is exact. ``n_buckets`` (a
    power of two) > max edge cost / delta + 1 slots are reused cyclically; a relaxation never
    lands in the bucket being settled (it adds at least ``delta``).

    Lazy deletion: an improved node is pushed again and its stale entries are skipped when popped, so a push
    is one sequential write and nothing is unlinked (1.8 pushes per node at 128^3). Each bucket is a stack of
    fixed-size chunks (``chunk`` entries: ``BUCKET_CHUNK``, fewer for many buckets,
    ``planning.exact.bucket_chunk``) drawn from one pool of ``n_chunks``; a spent chunk goes back to the pool.
    One float64 array carries the whole node state, so a neighbour costs one load: +inf unseen, the tentative
    cost (> 0) while queued, minus the final cost once settled, -inf blocked; a relaxation ``nd < work[w]`` is
    then false for settled and blocked nodes without a separate test. Against the previous doubly linked
    buckets this is 1.5x faster at 128^3 (``benchmarks/planner.py``).

    The drag force is computed per settled node from ``velocity`` (P,) in the field's own float
    dtype, as ``DragModel.force`` does (``factor`` x v x v in float64, so the same bits), which
    halves the bytes read per node for float32 fields; targets are marked by the sign of their
    velocity (positive on every target, or the caller takes the heap), restored on
    return, so settling a node reads nothing else. Node ids are unsigned in the inner loop:
    numba then skips its negative-index wraparound on every neighbour (13 % at 128^3). A bucket
    is drained into ``scratch_size`` slots and settled in order of its nodes' grid rows
    (``row``: the flat stride of one row; a counting sort), so that consecutive pops share cache
    lines (another 10-15 % at 128^3).

    A* in the same queue: a node waits in the bucket of its cost plus ``hplane[its padded x
    plane]`` (``plane``: the flat stride of one x plane; ``dplane[k]``: the plane step of
    neighbour offset k), a consistent lower bound on its cost to the nearest target
    (:func:`planning.exact.plane_heuristic`), so nodes that cannot be on a target's optimal path
    are never settled. With a consistent bound the reduced edge costs (cost + h(w) - h(u)) are
    non-negative, and the label-setting rule holds for ``delta`` no larger than the smallest of
    them; the caller scales the bound so that this is a fixed fraction of the smallest edge
    cost. ``hplane`` all zero is the plain search.

    Light nodes (delta-stepping's light edges, Meyer and Sanders 2003): a few voxels of a
    predicted field are near-still or still (zero drag), and a bucket width below their edge
    costs would leave thousands of empty buckets to scan. Nodes whose drag is under
    ``light_force`` (0: none) may relax a neighbour into the bucket being settled; such a
    neighbour, queued or already settled in this bucket, is (re)queued there and the bucket is
    drained again until it stays empty, so every node of a bucket has its final cost when the
    bucket is done. The search stops once the bucket that settled the last target is done.
    Every node of an optimal path to a target then lies in that bucket or an earlier one, so it
    is settled, with its final cost: the tight optimal DAG of every target (the tie-breaks) is
    complete.

    ``want_parent=False`` keeps no search tree: one random store less per relaxation (0.90x the
    128^3 search time, paired) for callers that read their paths off ``dist``
    alone (the tie-breaks); ``parent`` then comes back empty.

    Returns (dist, parent, expanded, status) as :func:`reverse_dijkstra` plus ``status``: 0 done;
    1 the pool ran out of chunks (call again with more); 2 a bucket held more entries than
    ``scratch_size`` (call again with more). The result is incomplete unless status is 0.
    ``dist`` is the node state array itself, rewritten in place (no second (P,) float64 array).
    """
    P = velocity.shape[0]
    C = chunk
    mask = n_buckets - 1
    work = np.empty(P)
    for n in range(P):
        work[n] = -INF if blocked[n] else INF
    parent = np.full(P if want_parent else 0, -1, np.int32)
    pool = np.empty(n_chunks * C, np.int32)
    link = np.empty(n_chunks, np.int32)  # the chunk below this one in its bucket, or the next free one
    for c in range(n_chunks - 1):
        link[c] = c + 1
    link[n_chunks - 1] = -1
    free = 0
    top = np.full(n_buckets, -1, np.int32)  # each bucket's top chunk (-1: empty)
    fill = np.zeros(n_buckets, np.int32)  # entries in that top chunk; chunks below it are full
    inv = 1.0 / delta
    uniq = np.unique(targets)
    for t in uniq:
        velocity[t] = -velocity[t]
    remaining = uniq.shape[0]
    work[goal] = 0.0
    current = np.int64(hplane[np.int64(goal) // plane] * inv)  # the goal's key: its bound alone
    s0 = current & mask
    top[s0] = free
    free = link[free]
    link[top[s0]] = -1
    pool[top[s0] * C] = goal
    fill[s0] = 1
    empty_run = 0
    expanded = 0
    status = 0
    done = False
    nnb = offsets.shape[0]
    offs = offsets.astype(np.int32)
    ugoal = np.uint64(goal)
    nrows = P // row + 1
    scratch = np.empty(scratch_size, np.int32)
    srt = np.empty(scratch_size, np.int32)
    counts = np.zeros(nrows, np.int64)
    while empty_run < n_buckets and not done and status == 0:
        slot = current & mask
        if top[slot] == -1:
            if remaining == 0 and uniq.shape[0] > 0:
                break  # the bucket that settled the last target is complete (none: every node)
            current += 1
            empty_run += 1
            continue
        empty_run = 0
        n = 0
        c = top[slot]
        f = fill[slot]
        while c != -1:
            base = c * C
            if n + f > scratch_size:
                status = 2
                break
            for i in range(f):
                scratch[n] = pool[base + i]
                n += 1
            below = link[c]
            link[c] = free
            free = c
            c = below
            f = C
        if status:
            break
        top[slot] = -1
        fill[slot] = 0
        # settled in order of grid row (counting sort): neighbouring pops share cache lines; a
        # bucket much smaller than the row count (wide drag ranges: thousands of thin buckets)
        # is not worth the count table's pass and is settled as drained
        order = scratch
        if 4 * n >= nrows:
            for i in range(nrows):
                counts[i] = 0
            for i in range(n):
                counts[scratch[i] // row] += 1
            acc = 0
            for i in range(nrows):
                cc = counts[i]
                counts[i] = acc
                acc += cc
            for i in range(n):
                pl = scratch[i] // row
                srt[counts[pl]] = scratch[i]
                counts[pl] += 1
            order = srt
        for i in range(n):
            u = np.uint64(order[i])
            du = work[u]
            if not du > 0.0 and u != ugoal:
                continue
            work[u] = -du
            expanded += 1
            vu = np.float64(velocity[u])
            if vu < 0.0:  # a target, settled for the first time: counted once
                vu = -vu
                velocity[u] = -velocity[u]
                remaining -= 1
            fu = factor * vu * vu
            if fu < light_force:
                # a light node may lower neighbours already settled in this bucket: they are
                # queued again (at their old cost, lowered by the relaxation below)
                for k in range(nnb):
                    w = np.uint64(np.int64(u) + offs[k])
                    ww = work[w]
                    if ww < 0.0 and ww > -INF and du + fu * lengths[k] < -ww:
                        work[w] = -ww
            xu = np.int64(u) // plane
            # a neighbour is one x plane either side at most: three bound values per node
            h_lo, h_mid, h_hi = hplane[xu - 1], hplane[xu], hplane[xu + 1]
            for k in range(nnb):
                w = np.uint64(np.int64(u) + offs[k])
                nd = du + fu * lengths[k]
                if nd < work[w]:
                    work[w] = nd
                    if want_parent:
                        parent[w] = np.int32(u)
                    dk = dplane[k]
                    hw = h_mid if dk == 0 else (h_lo if dk < 0 else h_hi)
                    s2 = np.int64((nd + hw) * inv) & mask
                    t2 = top[s2]
                    f2 = fill[s2]
                    if t2 == -1 or f2 == C:
                        if free == -1:
                            status = 1
                            done = True
                            break
                        nc = free
                        free = link[nc]
                        link[nc] = t2
                        top[s2] = nc
                        t2 = nc
                        f2 = 0
                    pool[t2 * C + f2] = w
                    fill[s2] = f2 + 1
            if done:
                break
    for t in uniq:
        if velocity[t] < 0.0:  # never settled (an incomplete search): unmarked here
            velocity[t] = -velocity[t]
    for n in range(P):  # report only settled costs, as the heap search does
        x = work[n]
        work[n] = -x if (x <= 0.0 and x > -INF) else INF
    return work, parent, expanded, status
