"""numba kernels of the planner, on a one-voxel-padded flat grid: ``heap`` (reverse Dijkstra, A*,
following a tree), ``buckets`` (the bucket-queue search and the drag statistics that choose it)
and ``tiebreak`` (the walk among equal-cost optimal paths)."""

from .buckets import BUCKET_CHUNK, count_free_below, free_force_stats, reverse_buckets
from .heap import INF, astar, follow, reset_touched, reverse_dijkstra
from .tiebreak import tie_break_paths

__all__ = [
    "BUCKET_CHUNK",
    "INF",
    "astar",
    "count_free_below",
    "follow",
    "free_force_stats",
    "reset_touched",
    "reverse_buckets",
    "reverse_dijkstra",
    "tie_break_paths",
]
