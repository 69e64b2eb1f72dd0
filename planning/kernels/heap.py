"""The planner's heap-based kernels on the padded flat grid: Dijkstra over reversed edges, A*
from one start, and following a search tree.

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


@njit(cache=True)
def astar(
    force,
    blocked,
    offsets,
    lengths,
    start,
    goal,
    coords,
    goal_xyz,
    h_per_m,
    voxel_m,
    dist,
    parent,
    pos,
    hnode,
    hkey,
    touched,
):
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
