"""Split conformal calibration of an ensemble's spread: an interval for the true energy of the
route it chose that holds its stated coverage.

For a trajectory with members' energies e_1..e_M (J) of the chosen path, the centre is their mean
and the scale their standard deviation (floored at 1e-6 of the centre, so a member-free spread
cannot divide by zero). The normalised residual is |true energy - centre| / scale. On the
calibration trajectories (the validation conditions, never the held-out ones) the conformal
quantile q is the ceil((n + 1) level)-th smallest residual; the interval centre +- q x scale then
covers a new exchangeable trajectory's true energy with probability at least ``level``
(Vovk et al. 2005; Lei et al. 2018, split conformal). Coverage is reported on the held-out
conditions per angle bin, with a bootstrap interval over conditions, and in the top and bottom
quarters of the spread (a conditional check: a useful spread keeps coverage in both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FLOOR = 1e-6


@dataclass(frozen=True)
class ConformalScale:
    """``quantile`` q of the normalised residuals at ``level``, from ``n_calibration`` trajectories."""

    level: float
    quantile: float
    n_calibration: int


def centre_and_scale(members: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """members (..., M, K) J -> centre and scale (..., K) J (mean and standard deviation)."""
    m = np.asarray(members, float)
    if m.ndim < 2 or m.shape[-2] < 2:
        raise ValueError(f"members of shape {m.shape}: expected (..., M, K) with at least 2 members")
    centre = m.mean(-2)
    return centre, np.maximum(m.std(-2, ddof=1), FLOOR * np.abs(centre))


def normalised_residuals(centre: np.ndarray, scale: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.abs(np.asarray(truth, float) - centre) / scale


def fit_scale(residuals: np.ndarray, level: float = 0.9) -> ConformalScale:
    """The split-conformal quantile of calibration ``residuals`` (any shape, flattened)."""
    if not 0 < level < 1:
        raise ValueError(f"level={level!r}: expected a coverage in (0, 1)")
    r = np.sort(np.asarray(residuals, float).ravel())
    if r.size == 0 or not np.isfinite(r).all():
        raise ValueError(
            f"calibration residuals: expected finite values, got {r.size} with "
            f"{int((~np.isfinite(r)).sum())} non-finite"
        )
    k = math.ceil((r.size + 1) * level)
    q = float(r[k - 1]) if k <= r.size else math.inf  # too few calibration points for this level
    return ConformalScale(float(level), q, int(r.size))


def covered(scale: ConformalScale, centre: np.ndarray, spread: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Bool array: the true energy lies in centre +- q x scale."""
    return normalised_residuals(centre, spread, truth) <= scale.quantile


def spread_quartile_coverage(hit: np.ndarray, spread: np.ndarray) -> tuple[float, float]:
    """Coverage (%) of the trajectories in the bottom and the top quarter of ``spread``."""
    s, h = np.asarray(spread, float).ravel(), np.asarray(hit, bool).ravel()
    lo, hi = np.quantile(s, [0.25, 0.75])
    return 100 * float(h[s <= lo].mean()), 100 * float(h[s >= hi].mean())
