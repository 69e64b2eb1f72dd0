"""A (condition, row) record's paths, stored compactly in its cache file.

Paths are (n, 3) voxel-index arrays; stored as the flat index of each node, delta-coded,
zlib-compressed and base64-encoded (a 36-path record at 128^3 takes a few kB, not hundreds).
Reports read the paths back instead of planning again.
"""

from __future__ import annotations

import base64
import zlib
from typing import Sequence

import numpy as np


def encode_paths(paths: Sequence[np.ndarray], shape: Sequence[int]) -> dict:
    """``paths``: K arrays (n_k, 3) of voxel indices on a grid of ``shape`` -> a JSON-able dict."""
    flat = [np.ravel_multi_index(np.asarray(p, np.int64).T, tuple(shape)) for p in paths]
    lengths = [len(f) for f in flat]
    joined = np.concatenate(flat) if flat else np.zeros(0, np.int64)
    deltas = np.diff(joined, prepend=0).astype(np.int64)
    return {"shape": [int(s) for s in shape], "lengths": lengths, "data": base64.b64encode(zlib.compress(deltas.tobytes(), 6)).decode("ascii")}


def decode_paths(stored: dict) -> list[np.ndarray]:
    """The inverse of :func:`encode_paths`: K arrays (n_k, 3) int64."""
    if not stored["lengths"]:
        return []
    deltas = np.frombuffer(zlib.decompress(base64.b64decode(stored["data"])), np.int64)
    flat = np.cumsum(deltas)
    ends = np.cumsum(stored["lengths"])
    return [np.stack(np.unravel_index(part, tuple(stored["shape"])), axis=1).astype(np.int64) for part in np.split(flat, ends[:-1])]
