"""numba kernels of the planner: Dijkstra over reversed edges and A*, on a padded flat grid.
One concept over 300 lines: the search's compiled inner loops, kept together because they share
the padded-grid layout and the heap.

The grid is padded by one solid voxel on every side, so neighbour indices never leave the array
and the inner loop needs no bounds checks. An 8-ary indexed heap with decrease-key holds the open
set (``hnode`` int32 ids, ``hkey`` float64 keys, ``pos`` int32 slot per node). Measured at 128^3 on
this machine, heap maintenance is ~90 % of the search (a plain scan over the same neighbours takes
0.04 s of ~0.5 s). In one process, 8-ary and 4-ary heaps were within noise of each other and
both ~20 % faster than a binary heap; 8-ary walks half the levels per pop and its eight keys
share one cache line.
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True, inline="always")
def _sift_up(hnode, hkey, pos, i):
    """Restore heap order upward from slot ``i`` (after a push or a decrease-key)."""
    node = hnode[i]
    key = hkey[i]
    while i > 0:
        parent = (i - 1) >> 3
        pk = hkey[parent]
        if pk <= key:
            break
        pn = hnode[parent]
        hnode[i] = pn
        hkey[i] = pk
        pos[pn] = i
        i = parent
    hnode[i] = node
    hkey[i] = key
    pos[node] = i


@njit(cache=True, inline="always")
def _sift_down(hnode, hkey, pos, i, size):
    node = hnode[i]
    key = hkey[i]
    while True:
        first = 8 * i + 1
        if first >= size:
            break
        best = first
        bkey = hkey[first]
        last = first + 8
        if last > size:
            last = size
        for c in range(first + 1, last):
            ck = hkey[c]
            if ck < bkey:
                best = c
                bkey = ck
        if bkey >= key:
            break
        bn = hnode[best]
        hnode[i] = bn
        hkey[i] = bkey
        pos[bn] = i
        i = best
    hnode[i] = node
    hkey[i] = key
    pos[node] = i


@njit(cache=True, inline="always")
def _pop(hnode, hkey, pos, size):
    """Remove the minimum; returns (node, key, new size). The popped node's pos becomes -2."""
    u = hnode[0]
    du = hkey[0]
    pos[u] = -2
    size -= 1
    if size > 0:
        hnode[0] = hnode[size]
        hkey[0] = hkey[size]
        _sift_down(hnode, hkey, pos, 0, size)
    return u, du, size


@njit(cache=True, inline="always")
def _push(hnode, hkey, pos, size, node, key):
    hnode[size] = node
    hkey[size] = key
    _sift_up(hnode, hkey, pos, size)
    return size + 1


@njit(cache=True)
def reverse_dijkstra(force, blocked, offsets, lengths, goal, targets):
    """Minimum cost from every node to ``goal``, stopping once all ``targets`` are settled.

    force: (P,) float64 drag force (N) per padded flat node; blocked: (P,) uint8;
    offsets: (26,) int64 flat neighbour offsets; lengths: (26,) float64 step lengths (m);
    goal: int; targets: (K,) int64. The forward edge n -> n' costs force[n'] * length, so the
    reversed relaxation from a settled node u to its neighbour w adds force[u] * length.
    Returns (dist (P,) J, inf where not settled; parent (P,) int32 next node toward the goal;
    expanded count).

    Memory traffic is what this loop costs, so each neighbour touches one int32 array (``pos``:
    heap slot, -1 unseen, -2 settled or blocked) before anything else; the tentative cost of a
    node in the heap is read from the heap itself, and ``dist`` is written once, on settling.
    """
    P = force.shape[0]
    dist = np.full(P, INF)
    parent = np.full(P, -1, np.int32)
    pos = np.full(P, -1, np.int32)
    for n in range(P):
        if blocked[n]:
            pos[n] = -2
    hnode = np.empty(P, np.int32)
    hkey = np.empty(P, np.float64)
    is_target = np.zeros(P, np.uint8)
    uniq = np.unique(targets)
    for t in uniq:
        is_target[t] = 1
    remaining = uniq.shape[0]
    size = _push(hnode, hkey, pos, 0, goal, 0.0)
    expanded = 0
    nnb = offsets.shape[0]
    offs = offsets.astype(np.int32)
    while size > 0:
        u, du, size = _pop(hnode, hkey, pos, size)
        dist[u] = du
        expanded += 1
        if is_target[u]:
            remaining -= 1
            if remaining == 0:
                break
        fu = force[u]
        for k in range(nnb):
            w = u + offs[k]
            pw = pos[w]
            if pw == -2:
                continue
            nd = du + fu * lengths[k]
            if pw == -1:
                parent[w] = u
                size = _push(hnode, hkey, pos, size, w, nd)
            elif nd < hkey[pw]:
                parent[w] = u
                hkey[pw] = nd
                _sift_up(hnode, hkey, pos, pw)
    return dist, parent, expanded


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
def reverse_buckets(velocity, factor, blocked, offsets, lengths, goal, targets, delta, n_buckets, n_chunks, chunk, row, scratch_size, hplane, plane, dplane, light_force, want_parent=True):
    """The search of :func:`reverse_dijkstra` with a bucket queue in place of the heap.

    Dinitz's label-setting rule: with bucket width ``delta`` no larger than the smallest edge cost,
    every node in the lowest non-empty bucket already has its final cost (any cheaper route would
    pass through a queued node at least ``delta`` cheaper, in an earlier bucket, and those are
    empty), so a bucket is settled in any fixed order and the result is exact. ``n_buckets`` (a
    power of two) > max edge cost / delta + 1 slots are reused cyclically; a relaxation never
    lands in the bucket being settled (it adds at least ``delta``).

    Lazy deletion: an improved node is pushed again and its stale entries are skipped when popped,
    so a push is one sequential write and nothing is unlinked (1.8 pushes per node at 128^3). Each
    bucket is a stack of fixed-size chunks (``chunk`` entries: ``BUCKET_CHUNK``, fewer for many buckets, ``planning.exact.bucket_chunk``) drawn
    from one pool of ``n_chunks``; a spent chunk goes back to the pool. One float64 array carries the whole node
    state, so a neighbour costs one load: +inf unseen, the tentative cost (> 0) while queued,
    minus the final cost once settled, -inf blocked; a relaxation ``nd < work[w]`` is then false
    for settled and blocked nodes without a separate test. Against the previous doubly linked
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


@njit(cache=True)
def astar(force, blocked, offsets, lengths, start, goal, coords, goal_xyz, h_per_m, voxel_m, dist, parent, pos, hnode, hkey, touched):
    """Forward A* from ``start`` to ``goal`` with h(n) = h_per_m x Euclidean distance (m).

    coords: (P, 3) int32 padded voxel coordinates. ``dist`` (P,) float64, ``parent`` (P,) int32,
    ``pos`` (P,) int32 (-1 unseen, -2 closed), ``hnode``, ``hkey`` and ``touched`` (P,) are
    work arrays reused between calls and restored by :func:`reset_touched`. Returns (cost J,
    expanded count, number of touched nodes); the path follows ``parent`` from goal to start.
    """
    nnb = offsets.shape[0]
    gx, gy, gz = goal_xyz[0], goal_xyz[1], goal_xyz[2]
    scale = h_per_m * voxel_m
    ntouch = 0
    dist[start] = 0.0
    parent[start] = -1
    touched[ntouch] = start
    ntouch += 1
    dx = coords[start, 0] - gx
    dy = coords[start, 1] - gy
    dz = coords[start, 2] - gz
    size = _push(hnode, hkey, pos, 0, start, scale * np.sqrt(dx * dx + dy * dy + dz * dz))
    expanded = 0
    cost = INF
    while size > 0:
        u, fu, size = _pop(hnode, hkey, pos, size)
        expanded += 1
        if u == goal:
            cost = dist[u]
            break
        du = dist[u]
        for k in range(nnb):
            w = u + offsets[k]
            if blocked[w]:
                continue
            pw = pos[w]
            if pw == -2:
                continue
            nd = du + force[w] * lengths[k]
            if pw == -1:
                touched[ntouch] = w
                ntouch += 1
                dist[w] = nd
                parent[w] = u
                dx = coords[w, 0] - gx
                dy = coords[w, 1] - gy
                dz = coords[w, 2] - gz
                size = _push(hnode, hkey, pos, size, w, nd + scale * np.sqrt(dx * dx + dy * dy + dz * dz))
            elif nd < dist[w]:
                # A closed node is never reopened: exact with a consistent heuristic (the
                # admissible one is), and the paper's inconsistent one runs as the paper ran it.
                hkey[pw] = hkey[pw] - dist[w] + nd
                dist[w] = nd
                parent[w] = u
                _sift_up(hnode, hkey, pos, pw)
    return cost, expanded, ntouch


@njit(cache=True)
def reset_touched(touched, ntouch, dist, parent, pos):
    for i in range(ntouch):
        n = touched[i]
        dist[n] = INF
        parent[n] = -1
        pos[n] = -1


@njit(cache=True)
def follow(parent, start, goal, max_len):
    """Node sequence from ``start`` along ``parent`` to ``goal`` (flat padded ids)."""
    out = np.empty(max_len, np.int64)
    n = start
    L = 0
    while True:
        out[L] = n
        L += 1
        if n == goal or L >= max_len:
            break
        n = parent[n]
        if n < 0:
            break
    return out[:L]


@njit(cache=True)
def tie_break_paths(dist, force, blocked, offsets, lengths, target, goal, strides, rand_ws, geometric, rel_tol, stamp, st, stack, nodes, local):
    """Among the equal-cost optimal paths from ``target``, the one of least summed node weight,
    for several weightings at once.

    ``dist`` is the exact cost-to-goal of :func:`reverse_dijkstra` (inf where not settled). An
    edge n -> m is *tight* when dist[m] < dist[n] and dist[m] + force[m] * length <= dist[n] x
    (1 + rel_tol): every optimal path uses tight edges only, and they form a DAG (dist falls
    strictly), so the least-weight path through it is a dynamic programme over its nodes in
    increasing dist. The weight of a node is its squared distance (voxels^2) from the straight
    segment target -> goal (the geometric tie-break) or ``rand_ws[s, node]`` (a random
    tie-break). Equal weights fall to the first neighbour in offset
    order, so the result is deterministic. The path costs at most (steps x rel_tol) relative
    more than the optimum. The tight DAG is found, sorted and indexed once per start and only the
    dynamic programme runs per weighting (a geometric path plus five random ones for ``current`` at 128^3: 3x faster than
    one DAG per weighting).

    ``rand_ws`` (S, P) float64: S random weightings; ``geometric``: also (first) the geometric
    one. ``local`` (P,) int32 is scratch like ``stamp``, ``stack`` and ``nodes``. Returns
    (coords (sum L, 3) int64 unpadded voxel indices of every path, target first, one after the
    other; lengths (G,) int64; reached (G,) bool: False where zero-drag voxels broke the DAG and
    the path stops short of the goal), G = geometric + S.
    """
    nnb = offsets.shape[0]
    s0, s1 = strides[0], strides[1]
    g0, g1, g2 = goal // s0, (goal % s0) // s1, goal % s1
    t = target
    t0, t1, t2 = t // s0, (t % s0) // s1, t % s1
    d0, d1, d2 = float(g0 - t0), float(g1 - t1), float(g2 - t2)
    dd = d0 * d0 + d1 * d1 + d2 * d2
    # 1. nodes of the tight DAG reachable from the target
    cnt = 0
    top = 0
    stack[top] = t
    top += 1
    stamp[t] = st
    while top > 0:
        top -= 1
        u = stack[top]
        nodes[cnt] = u
        cnt += 1
        if u == goal:
            continue
        du = dist[u]
        lim = du * (1.0 + rel_tol)
        for k in range(nnb):
            w = u + offsets[k]
            if blocked[w]:
                continue
            dw = dist[w]
            if dw < du and dw + force[w] * lengths[k] <= lim and stamp[w] != st:
                stamp[w] = st
                stack[top] = w
                top += 1
    # 2. in increasing dist (successors first), with each node's tight successors as local indices
    keys = np.empty(cnt, np.float64)
    for i in range(cnt):
        keys[i] = dist[nodes[i]]
    order = np.argsort(keys, kind="mergesort")
    sn = np.empty(cnt, np.int64)
    for i in range(cnt):
        sn[i] = nodes[order[i]]
        local[sn[i]] = i
    ptr = np.zeros(cnt + 1, np.int64)
    succ = np.empty(cnt * nnb, np.int32)
    e = 0
    for i in range(cnt):
        u = sn[i]
        if u != goal:
            du = dist[u]
            lim = du * (1.0 + rel_tol)
            for k in range(nnb):
                w = u + offsets[k]
                if blocked[w] or stamp[w] != st:
                    continue
                dw = dist[w]
                if dw < du and dw + force[w] * lengths[k] <= lim:
                    succ[e] = local[w]
                    e += 1
        ptr[i + 1] = e
    # 3. one dynamic programme per weighting: least summed weight to the goal
    n_ways = rand_ws.shape[0] + (1 if geometric else 0)
    score = np.empty(cnt, np.float64)
    choice = np.empty(cnt, np.int64)
    out = np.empty((n_ways * cnt, 3), np.int64)
    lens = np.zeros(n_ways, np.int64)
    reached = np.zeros(n_ways, np.bool_)
    L = 0
    for way in range(n_ways):
        geo = geometric and way == 0
        ri = way - 1 if geometric else way
        for i in range(cnt):
            u = sn[i]
            if geo:
                u0, u1, u2 = u // s0, (u % s0) // s1, u % s1
                p0, p1, p2 = float(u0 - t0), float(u1 - t1), float(u2 - t2)
                s = 0.0
                if dd > 0:
                    s = (p0 * d0 + p1 * d1 + p2 * d2) / dd
                    s = min(1.0, max(0.0, s))
                q0, q1, q2 = p0 - s * d0, p1 - s * d1, p2 - s * d2
                wu = q0 * q0 + q1 * q1 + q2 * q2
            else:
                wu = rand_ws[ri, u]
            choice[i] = -1
            if u == goal:
                score[i] = wu
                continue
            best = np.inf
            for j in range(ptr[i], ptr[i + 1]):
                c = succ[j]
                if score[c] < best:
                    best = score[c]
                    choice[i] = c
            score[i] = wu + best
        i = local[t]
        n = 0
        while n < cnt:
            u = sn[i]
            out[L, 0] = u // s0 - 1
            out[L, 1] = (u % s0) // s1 - 1
            out[L, 2] = u % s1 - 1
            L += 1
            n += 1
            if u == goal:
                reached[way] = True
                break
            i = choice[i]
            if i < 0:
                break
        lens[way] = n
    return out[:L], lens, reached
