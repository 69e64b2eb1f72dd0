"""Speed x angle bins of the benchmark protocol (docs/evaluation.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPEED_EDGES = (0.3, 1.0, 2.0, 3.0, 4.0, 5.0)  # m/s
ANGLE_EDGES = (0.0, 15.0, 30.0, 45.0, 50.0)  # deg


@dataclass(frozen=True)
class Bins:
    """Half-open bins [lo, hi), the last of each axis closed; values outside get index -1."""

    speed_edges: tuple[float, ...] = SPEED_EDGES
    angle_edges: tuple[float, ...] = ANGLE_EDGES

    @classmethod
    def of(cls, speed_edges=None, angle_edges=None) -> "Bins":
        """Bins from configured edges (eval.speed_edges / eval.angle_edges); None: the protocol's."""

        def edges(v, default, key):
            if v is None:
                return default
            e = tuple(float(x) for x in v)
            if len(e) < 2 or any(b <= a for a, b in zip(e, e[1:])):
                raise ValueError(f"eval.{key}={list(v)}: expected at least two increasing edges")
            return e

        return cls(edges(speed_edges, SPEED_EDGES, "speed_edges"), edges(angle_edges, ANGLE_EDGES, "angle_edges"))

    @staticmethod
    def _index(values: np.ndarray, edges) -> np.ndarray:
        e = np.asarray(edges, float)
        v = np.asarray(values, float)
        idx = np.searchsorted(e, v + 1e-9, side="right") - 1
        idx = np.where(np.isclose(v, e[-1]), len(e) - 2, idx)
        return np.where((v < e[0] - 1e-9) | (v > e[-1] + 1e-9), -1, idx)

    def speed_bin(self, speed) -> np.ndarray:
        return self._index(speed, self.speed_edges)

    def angle_bin(self, angle) -> np.ndarray:
        return self._index(np.abs(angle), self.angle_edges)

    def speed_label(self, i: int) -> str:
        return f"{self.speed_edges[i]:g}-{self.speed_edges[i + 1]:g} m/s"

    def angle_label(self, j: int) -> str:
        return f"{self.angle_edges[j]:g}-{self.angle_edges[j + 1]:g} deg"

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.speed_edges) - 1, len(self.angle_edges) - 1
