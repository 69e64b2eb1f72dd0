"""Drag and edge cost of the AUV (docs/evaluation.md), SI units throughout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DragModel:
    """Quadratic drag F_D = 0.5 rho v^2 C_D A of the AUV (GRAALtech X300 class by default).

    rho: kg/m^3; drag_coefficient: dimensionless; frontal_area: m^2.
    """

    rho: float = 1025.16
    drag_coefficient: float = 0.150
    frontal_area: float = 0.051

    @property
    def factor(self) -> float:
        """0.5 rho C_D A, in kg/m: drag force (N) per (m/s)^2."""
        return 0.5 * self.rho * self.drag_coefficient * self.frontal_area

    def force(self, velocity: np.ndarray) -> np.ndarray:
        """Drag force (N) at velocity magnitude ``velocity`` (m/s), same shape, float64."""
        v = np.asarray(velocity, dtype=np.float64)
        return self.factor * v * v
