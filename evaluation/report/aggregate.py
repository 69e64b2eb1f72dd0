"""Cached records of one report, indexed by row and condition, with speed x angle bins."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from evaluation.report.bins import Bins
from evaluation.score.records import Record
from evaluation.score.sources import BASELINE, REFERENCE, TRAJECTORY


class Aggregate:
    """Records indexed by planner, with per-trajectory arrays aligned across planners."""

    def __init__(self, records: Sequence[Record], bins: Bins = Bins()):
        self.bins = bins
        by: dict[str, dict[int, Record]] = {}
        for r in records:
            by.setdefault(r.planner, {})[r.index] = r
        self.planners = list(by)
        self.by = by
        # a row's kind (evaluation/score/sources.py) travels in its records
        self.kind = {p: next(iter(rs.values())).kind for p, rs in by.items()}
        ref = by[REFERENCE]
        self.conditions = sorted(ref)
        self.speed = np.array([ref[i].speed for i in self.conditions])
        self.angle = np.array([ref[i].angle for i in self.conditions])
        self.sbin = bins.speed_bin(self.speed)
        self.abin = bins.angle_bin(self.angle)

    def values(self, planner: str, metric: str, mask: np.ndarray | None = None) -> np.ndarray:
        """(n_conditions_in_mask, n_starts) per-trajectory values, or (n,) for search_seconds."""
        conds = [
            c for c, m in zip(self.conditions, mask if mask is not None else np.ones(len(self.conditions), bool)) if m
        ]
        if metric == "search_seconds":
            return np.array([self.by[planner][c].search_seconds for c in conds], float)
        return np.array([self.by[planner][c].per_start(metric) for c in conds], float)

    def valid(self, planner: str, mask: np.ndarray | None = None) -> np.ndarray:
        """(n_conditions_in_mask, n_starts) bool: collision-free trajectories of ``planner``."""
        conds = [
            c for c, m in zip(self.conditions, mask if mask is not None else np.ones(len(self.conditions), bool)) if m
        ]
        return np.array([~self.by[planner][c].collision for c in conds]).reshape(len(conds), -1)

    def can_collide(self, planner: str) -> bool:
        """Trajectory rows (path approximators) can collide; the planners' paths cannot."""
        return self.kind[planner] == TRAJECTORY

    def surrogates(self) -> list[str]:
        """Every row that is not a baseline: the rows whose benefit recovered is reported."""
        return [p for p in self.planners if self.kind[p] != BASELINE]

    def bin_mask(self, si: int | None, ai: int | None) -> np.ndarray:
        m = (self.sbin >= 0) & (self.abin >= 0)
        if si is not None:
            m &= self.sbin == si
        if ai is not None:
            m &= self.abin == ai
        return m

    def cells(self):
        S, A = self.bins.shape
        for si in range(S):
            for ai in range(A):
                m = self.bin_mask(si, ai)
                if m.any():
                    yield si, ai, m
