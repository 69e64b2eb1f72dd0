"""The tie-break walk: among the equal-cost optimal paths a search found, the one of least summed
node weight, for several weightings at once (the geometric tie-break and its random samples)."""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True)
def tie_break_paths(
    dist,
    force,
    blocked,
    offsets,
    lengths,
    target,
    goal,
    strides,
    rand_ws,
    geometric,
    rel_tol,
    stamp,
    st,
    stack,
    nodes,
    local,
):
    """Among the equal-cost optimal paths from ``target``, the one of least summed node weight,
    for several weightings at once.

    ``dist`` is the exact cost-to-goal of :func:`reverse_dijkstra` (inf where not settled). An edge n -> m is
    *tight* when dist[m] < dist[n] and dist[m] + force[m] * length <= dist[n] x (1 + rel_tol): every optimal
    path uses tight edges only, and they form a DAG (dist falls strictly), so the least-weight path through it
    is a dynamic programme over its nodes in increasing dist. The weight of a node is its squared distance
    (voxels^2) from the straight segment target -> goal (the geometric tie-break) or ``rand_ws[s, node]`` (a
    random tie-break). Equal weights fall to the first neighbour in offset order, so the result is
    deterministic. The path costs at most (steps x rel_tol) relative more than the optimum. The tight DAG is
    found, sorted and indexed once per start and only the dynamic programme runs per weighting (a geometric
    path plus five random ones for ``current`` at 128^3: 3x faster than one DAG per weighting).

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
