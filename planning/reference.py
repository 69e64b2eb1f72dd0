"""An independent reference graph for checking and benchmarking the planner (scipy.sparse).

Not used by :func:`planning.plan`; the tests compare against Dijkstra on this graph and
``benchmarks/planner.py`` times scipy on it.
"""

from __future__ import annotations

import numpy as np

from .drag import DragModel


def csgraph(
    velocity: np.ndarray, solid: np.ndarray, voxel_m: float, drag: DragModel = DragModel(), reverse: bool = False
):
    """CSR matrix of the 26-connected planning graph over flat C-order voxel indices.

    Forward edge n -> n' weighs F_D(n') x step length; ``reverse=True`` stores each edge as
    n' -> n (same weight), for one search from the goal.
    """
    import scipy.sparse as sp

    shape = velocity.shape
    N = int(np.prod(shape))
    idx = np.arange(N).reshape(shape)
    F = drag.force(velocity).ravel()
    free = ~np.asarray(solid, bool).ravel()
    rows, cols, w = [], [], []
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            for c in (-1, 0, 1):
                if (a, b, c) == (0, 0, 0):
                    continue
                s_src = tuple(slice(max(0, -d), n - max(0, d)) for d, n in zip((a, b, c), shape))
                s_dst = tuple(slice(max(0, d), n - max(0, -d)) for d, n in zip((a, b, c), shape))
                src, dst = idx[s_src].ravel(), idx[s_dst].ravel()
                m = free[src] & free[dst]
                src, dst = src[m], dst[m]
                rows.append(dst if reverse else src)
                cols.append(src if reverse else dst)
                w.append(F[dst] * np.sqrt(a * a + b * b + c * c) * voxel_m)
    return sp.csr_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))
