"""Row sources: what each row of the benchmark plans on (docs/evaluation.md).

Every row of a report comes from a source with a ``name``, a cache ``fingerprint`` and a
``kind``, the one place a row's kind is decided:

* ``baseline``: the built-in rows (:func:`baseline_sources`): ``current`` (:class:`CurrentSource`),
  ``cfd`` (:class:`TruthSource`, the exact optimum on the truth) and the paper's mean-drag A* on
  the truth; never called surrogates, never scored on reconstruction.
* ``field``: a surrogate that maps one condition to a velocity field (R, R, R) m/s on the
  planning grid, planned on by the exact search and scored on reconstruction:
  :class:`CheckpointSource`, and the oracles ``TruthSource(kind="field")`` / ``CurrentSource()``
  that check the scoring maths (exactly 100 % and 0 % of the benefit).
* ``trajectory``: a path approximator that gives waypoints, no field (:class:`PathNNSource`);
  its rasterised trajectories can collide.

Every source derives from :class:`Source`, which defaults what a row kind may add (its job group,
its tie-break samples, extra record columns, the checkpoint files it reads): the scoring stage
asks a source, never probes its type or attributes, so a new row kind is one new class.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning import current_field

from surrogates.inference.settings import InferenceSettings

BASELINE, FIELD, TRAJECTORY = "baseline", "field", "trajectory"
REFERENCE = "current"  # the row every benefit is measured from (0 %), and its noise floor
PAPER_ASTAR = "cfd_paper_astar"


@dataclass(kw_only=True)
class Source:
    """The interface every row source implements, and the fields every row has, held once:
    ``name``, ``fingerprint`` (cache key), ``kind``, ``group`` (rows of one group share a job: an
    ensemble's members are predicted once), ``tie_break_samples`` (random tie-breaks of the
    search's equal-cost paths: current's noise floor), ``method`` / ``heuristic`` of the search.
    Keyword-only here, so a subclass's own fields come first in its constructor. A field source
    also gives ``predict(speed, angle, resolution, truth, solid) -> (field m/s, seconds)``; a
    trajectory source ``trajectories(...)``.
    """

    name: str = ""
    fingerprint: str = ""
    kind: str = FIELD
    group: str = ""
    tie_break_samples: int = 0
    method: str = "exact"
    heuristic: str = "admissible"

    @property
    def job_group(self) -> str:
        return self.group or self.name

    def checkpoint_files(self) -> list[str]:
        """Every file the row reads (its provenance in a report)."""
        return []

    def training_file(self) -> str | None:
        """The one 3D-model checkpoint a row plans with, whose training run it belongs to; None
        for a row of several (an ensemble is its own run) or of none."""
        return None

    def timing_pipeline(self):
        """The surrogate pipeline the timing table times, or None."""
        return None

    def record_extras(self, paths, speed: float, angle: float, resolution: int, voxel_m: float) -> dict:
        """Extra columns of a field row's record (an ensemble's per-member energies)."""
        return {}

    def run_record(self) -> dict:
        """How the row ran its surrogate (slice model, settings and where they came from), for the
        report; {} for rows without one."""
        return {}

    def mirror_planes(self) -> tuple[str, ...]:
        """The mirror planes the row averages into its fields (checked against the truth)."""
        return ()


def file_fingerprint(*paths: str | Path) -> str:
    h = hashlib.sha1()
    for p in paths:
        with open(p, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()[:12]


@dataclass
class CheckpointSource(Source):
    """The hierarchical pipeline of a slice-model and a 3D-model checkpoint."""

    name: str = field()  # positional, first (the base's is keyword-only)
    slice_ckpt: str
    volume_ckpt: str
    inference: InferenceSettings = InferenceSettings()
    settings_from: str = "config"  # or "inference.json": the checkpoint's own run settings
    _pipe: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        for p in (self.slice_ckpt, self.volume_ckpt):
            if not Path(p).is_file():
                raise FileNotFoundError(f"{p}: checkpoint not found (surrogate '{self.name}')")
        if not self.fingerprint:
            self.fingerprint = file_fingerprint(self.slice_ckpt, self.volume_ckpt) + self.inference.cache_suffix()

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_pipe"] = None
        return d

    @property
    def pipeline(self):
        """The loaded :class:`surrogates.inference.pipeline.SurrogatePipeline` (loaded on first use)."""
        if self._pipe is None:
            self._pipe = self.inference.pipeline(self.slice_ckpt, self.volume_ckpt)
        return self._pipe

    def predict(
        self, speed: float, angle: float, resolution: int, truth: np.ndarray, solid: np.ndarray
    ) -> tuple[np.ndarray, float]:
        p = self.pipeline.predict(speed, angle, resolution)
        return p.velocity, p.total_seconds

    def checkpoint_files(self) -> list[str]:
        return [self.slice_ckpt, self.volume_ckpt]

    def training_file(self) -> str | None:
        return self.volume_ckpt

    def run_record(self) -> dict:
        return {
            "slice_ckpt": str(Path(self.slice_ckpt).resolve()),
            **self.inference.as_record(),
            "settings_from": self.settings_from,
        }

    def mirror_planes(self) -> tuple[str, ...]:
        return self.inference.symmetry

    def timing_pipeline(self):
        return self.pipeline


@dataclass
class TruthSource(Source):
    """Returns the ground truth: recovers 100 % of the benefit by construction (``cfd``)."""

    def __post_init__(self):
        self.name = self.name or "oracle_truth"
        self.fingerprint = self.fingerprint or "truth"

    def predict(self, speed, angle, resolution, truth, solid):
        t0 = time.perf_counter()
        return np.array(truth, copy=True), time.perf_counter() - t0


@dataclass
class CurrentSource(Source):
    """Returns the ``current`` field: recovers 0 % of the benefit by construction. As the
    ``current`` baseline it also measures the noise floor: ``tie_break_samples`` random
    tie-breaks of its equal-cost paths."""

    def __post_init__(self):
        self.name = self.name or "oracle_current"
        self.fingerprint = self.fingerprint or "current"

    def predict(self, speed, angle, resolution, truth, solid):
        t0 = time.perf_counter()
        return current_field(truth, solid), time.perf_counter() - t0


@dataclass
class PathNNSource(Source):
    """A path approximator (Current_NN or CFD_NN): trajectories straight from (U, theta, start,
    goal), no field. Scored by waypoints on the ground truth."""

    name: str = field()  # positional, first (the base's is keyword-only)
    ckpt: str
    _net: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        self.kind = TRAJECTORY
        if not Path(self.ckpt).is_file():
            raise FileNotFoundError(f"{self.ckpt}: checkpoint not found (path approximator '{self.name}')")
        if not self.fingerprint:
            self.fingerprint = file_fingerprint(self.ckpt)

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_net"] = None
        return d

    def checkpoint_files(self) -> list[str]:
        return [self.ckpt]

    def trajectories(
        self, speed: float, angle: float, starts_m: np.ndarray, goal_m: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """(K, 3) starts in metres -> (K, n, 3) waypoints (m) and seconds per trajectory."""
        import torch

        if self._net is None:
            from surrogates.checkpoints.loading import load_module

            self._net = load_module(self.ckpt, expect="PathNNModule", role=f"path_nn.{self.name}").net.eval()
        K = len(starts_m)
        with torch.no_grad():
            args = (
                torch.full((K,), float(speed)),
                torch.full((K,), float(angle)),
                torch.as_tensor(starts_m, dtype=torch.float32),
                torch.as_tensor(np.repeat(np.asarray(goal_m, np.float32)[None], K, 0)),
            )
            t0 = time.perf_counter()
            out = self._net(*args)
            secs = (time.perf_counter() - t0) / K
        return out.numpy().astype(np.float64), secs


def baseline_sources(paper_heuristic: bool = False, tie_break_samples: int = 0) -> list:
    """The built-in rows every report has: ``current``, ``cfd``, and the paper's A* on the truth."""
    rows = [
        CurrentSource(name="current", fingerprint="current", kind=BASELINE, tie_break_samples=int(tie_break_samples)),
        TruthSource(name="cfd", fingerprint="cfd", kind=BASELINE),
    ]
    if paper_heuristic:
        rows.append(
            TruthSource(
                name=PAPER_ASTAR, fingerprint=PAPER_ASTAR, kind=BASELINE, method="astar", heuristic="paper_mean"
            )
        )
    return rows
