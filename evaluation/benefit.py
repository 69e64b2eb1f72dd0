"""Benefit recovered, (M_current - M_surrogate) / (M_current - M_cfd), and its noise rules."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .aggregate import Aggregate


def pct(a: float, b: float) -> float:
    return 100.0 * (a - b) / b if b else float("nan")


def cfd_change(agg: Aggregate, metric: str, mask: np.ndarray) -> float:
    """% change of ``cfd`` against ``current`` in the mean of ``metric`` over the trajectories of
    ``mask`` (negative: cfd lower); the reference every benefit is a share of."""
    return pct(agg.values("cfd", metric, mask).mean(), agg.values("current", metric, mask).mean())


@dataclass(frozen=True)
class Benefit:
    value: float  # fraction; nan when undefined
    defined: bool
    reason: str = ""


def benefit_recovered(current: np.ndarray, cfd: np.ndarray, surrogate: np.ndarray, noise_sigmas: float = 2.0, tie_spread: float = 0.0, lower_is_better: bool = True) -> Benefit:
    """(M_current - M_surrogate) / (M_current - M_cfd) over paired trajectories.

    Undefined when CFD does not improve on ``current`` (it is the reference of what the wake is
    worth), when the CFD benefit is within ``noise_sigmas`` standard errors of the paired
    differences d = M_current - M_cfd (start-sampling noise), or when it is no larger than
    ``tie_spread``, the range of ``current``'s mean over random tie-breaks (same units).
    """
    sign = 1.0 if lower_is_better else -1.0
    d = sign * (np.asarray(current, float) - np.asarray(cfd, float)).ravel()
    ds = sign * (np.asarray(current, float) - np.asarray(surrogate, float)).ravel()
    if d.size == 0:
        return Benefit(float("nan"), False, "no collision-free trajectories")
    denom = d.mean()
    se = d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else 0.0
    if denom <= 0:
        return Benefit(float("nan"), False, f"CFD does not improve on current ({denom:.3g})")
    if denom <= noise_sigmas * se:
        return Benefit(float("nan"), False, f"CFD benefit {denom:.3g} within {noise_sigmas} SE ({se:.3g}) of zero")
    if denom <= tie_spread:
        return Benefit(float("nan"), False, f"CFD benefit {denom:.3g} within the current tie-break spread ({tie_spread:.3g})")
    return Benefit(float(ds.mean() / denom), True)


TIE_BREAK_COLUMNS = {"energy_j": "energy_j_tie_breaks", "high_velocity_cells": "high_velocity_cells_tie_breaks"}
BENEFIT_METRICS = ("energy_j", "high_velocity_cells")


def tie_break_means(agg: Aggregate, metric: str, mask: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """(S,) mean of ``metric`` for ``current`` under each of its S random tie-breaks over the
    trajectories of ``mask`` (and ``valid``, a (n, K) selection); empty when none were run."""
    key = TIE_BREAK_COLUMNS.get(metric)
    conds = [c for c, k in zip(agg.conditions, mask) if k]
    if key is None or not conds or any(key not in agg.by["current"][c] for c in conds):
        return np.zeros(0)
    arr = np.array([agg.by["current"][c][key] for c in conds], float)  # (n, S, K)
    if valid is not None:
        return np.array([arr[:, s][valid].mean() for s in range(arr.shape[1])]) if valid.any() else np.zeros(0)
    return arr.mean(axis=(0, 2))


def bin_benefit(agg: Aggregate, planner: str, metric: str, mask: np.ndarray) -> Benefit:
    """Benefit recovered by ``planner`` over the collision-free trajectories of ``mask``, with
    the start-sampling and tie-break noise rules."""
    ok = agg.valid(planner, mask)
    cur, cfd, sur = (agg.values(p, metric, mask)[ok] for p in ("current", "cfd", planner))
    tb = tie_break_means(agg, metric, mask, ok)
    spread = float(np.ptp(tb)) if tb.size > 1 else 0.0
    return benefit_recovered(cur, cfd, sur, tie_spread=spread)
