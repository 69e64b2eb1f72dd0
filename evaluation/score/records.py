"""The (condition, row) record (:class:`Record`), and its paths stored compactly in its cache file.

Paths are (n, 3) voxel-index arrays; stored as the flat index of each node, delta-coded,
zlib-compressed and base64-encoded (a 36-path record at 128^3 takes a few kB, not hundreds).
Reports read the paths back instead of planning again.
"""

from __future__ import annotations

import base64
import zlib
from dataclasses import MISSING, dataclass, fields
from typing import Sequence

import numpy as np


def encode_paths(paths: Sequence[np.ndarray], shape: Sequence[int]) -> dict:
    """``paths``: K arrays (n_k, 3) of voxel indices on a grid of ``shape`` -> a JSON-able dict."""
    flat = [np.ravel_multi_index(np.asarray(p, np.int64).T, tuple(shape)) for p in paths]
    lengths = [len(f) for f in flat]
    joined = np.concatenate(flat) if flat else np.zeros(0, np.int64)
    deltas = np.diff(joined, prepend=0).astype(np.int64)
    return {
        "shape": [int(s) for s in shape],
        "lengths": lengths,
        "data": base64.b64encode(zlib.compress(deltas.tobytes(), 6)).decode("ascii"),
    }


def decode_paths(stored: dict) -> list[np.ndarray]:
    """The inverse of :func:`encode_paths`: K arrays (n_k, 3) int64."""
    if not stored["lengths"]:
        return []
    deltas = np.frombuffer(zlib.decompress(base64.b64decode(stored["data"])), np.int64)
    flat = np.cumsum(deltas)
    ends = np.cumsum(stored["lengths"])
    return [
        np.stack(np.unravel_index(part, tuple(stored["shape"])), axis=1).astype(np.int64)
        for part in np.split(flat, ends[:-1])
    ]


PER_START_METRICS = ("energy_j", "length_m", "high_velocity_cells", "turbulent_cells")
TIE_BREAK_METRICS = ("energy_j", "high_velocity_cells")


@dataclass(frozen=True, eq=False)
class Record:
    """One (condition, row) result. The scoring stage (``benchmark``) writes it, as a cache entry
    (:meth:`to_entry`); the reports read it (``report.aggregate``). K = the condition's starts.

    Per-start arrays (K,): ``energy_j`` J on the truth, ``length_m`` m, ``high_velocity_cells``
    and ``turbulent_cells`` counts, ``collision`` bool, ``planned_cost_j`` J on the row's own
    field (NaN for trajectory rows). ``starts`` (K, 3) voxel indices. ``paths``: the chosen paths,
    encoded (:func:`encode_paths`). Field rows scored on reconstruction carry ``recon`` (the
    field scores), ``fid_features`` and ``lpips`` (None when unavailable, ``lpips_reason`` says
    why); an ensemble row ``member_energy_j`` (M, K) J; ``current`` with random tie-breaks
    ``energy_j_tie_breaks`` / ``high_velocity_cells_tie_breaks`` (S, K). ``split``: the
    condition's split for this row, set when a report is made.
    """

    planner: str
    kind: str
    index: int
    speed: float
    angle: float
    starts: np.ndarray
    energy_j: np.ndarray
    length_m: np.ndarray
    high_velocity_cells: np.ndarray
    turbulent_cells: np.ndarray
    collision: np.ndarray
    planned_cost_j: np.ndarray
    search_seconds: float
    field_seconds: float
    queue: str
    paths: dict | None = None
    seconds_per_trajectory: float | None = None
    recon: dict | None = None
    fid_features: dict | None = None
    lpips: dict | None = None
    lpips_reason: str | None = None
    member_energy_j: np.ndarray | None = None
    n_members: int | None = None
    energy_j_tie_breaks: np.ndarray | None = None
    high_velocity_cells_tie_breaks: np.ndarray | None = None
    split: str = ""

    @property
    def n_starts(self) -> int:
        return len(self.starts)

    def per_start(self, metric: str) -> np.ndarray:
        """(K,) values of one of :data:`PER_START_METRICS`."""
        if metric not in PER_START_METRICS:
            raise KeyError(f"{metric!r}: expected one of {PER_START_METRICS}")
        return getattr(self, metric)

    def tie_breaks(self, metric: str) -> np.ndarray | None:
        """(S, K) ``metric`` under the S random tie-breaks, or None when none were run."""
        if metric not in TIE_BREAK_METRICS:
            return None
        return getattr(self, f"{metric}_tie_breaks")

    @classmethod
    def from_entry(cls, entry: dict, where: str = "cache entry") -> "Record":
        """The record of a cache entry (JSON object); ValueError naming ``where`` and the key
        for a missing or unknown key."""
        names = {f.name for f in fields(cls)}
        unknown = set(entry) - names - {"checksum"}
        if unknown:
            raise ValueError(
                f"{where}: unknown key(s) {sorted(unknown)}; expected those of evaluation.score.records.Record"
            )
        missing = [f.name for f in fields(cls) if f.default is MISSING and f.name not in entry]
        if missing:
            raise ValueError(f"{where}: key(s) {missing} missing")
        kw = {k: v for k, v in entry.items() if k != "checksum"}
        for k in ("energy_j", "length_m", "planned_cost_j"):
            kw[k] = np.asarray(kw[k], float)
        for k in ("high_velocity_cells", "turbulent_cells"):
            kw[k] = np.asarray(kw[k])  # counts: int64 from the planner, float where averaged
        kw["collision"] = np.asarray(kw["collision"], bool)
        kw["starts"] = np.asarray(kw["starts"], np.int64).reshape(-1, 3)
        for k in ("member_energy_j", "energy_j_tie_breaks", "high_velocity_cells_tie_breaks"):
            if kw.get(k) is not None:
                kw[k] = np.asarray(kw[k], float)
        kw["index"], kw["speed"], kw["angle"] = int(kw["index"]), float(kw["speed"]), float(kw["angle"])
        return cls(**kw)

    def to_entry(self) -> dict:
        """The JSON-able cache entry (no None-valued optional keys)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.default is None or (f.name == "split" and not v):
                continue
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out
