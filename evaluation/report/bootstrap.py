"""Bootstrap intervals over independent units (conditions), one helper for every table.

The resampling is :func:`scipy.stats.bootstrap`'s (units drawn with replacement, seeded); a
statistic is any function of the drawn unit indices, so several rows scored on the same draws
are paired. Resamples where a statistic is undefined (nan, e.g. a benefit whose CFD reference
vanished) are dropped, and the interval is nan when more than half of them are.
"""

from __future__ import annotations

import warnings
from typing import Callable

import numpy as np
from scipy.stats import bootstrap


def resample_distribution(
    stat: Callable[[np.ndarray], object], n_units: int, n_boot: int = 1000, seed: int = 0, vectorized: bool = False
) -> np.ndarray:
    """(..., n_boot) values of ``stat(indices)`` over ``n_boot`` resamples of ``n_units`` units
    (``stat`` may return a scalar or an array: one value per paired statistic).

    ``vectorized``: ``stat`` takes every resample at once, (B, n_units) indices, and returns
    (..., B); the same draws as one call per resample (scipy draws them alike either way)."""
    if n_units < 1 or n_boot < 1:
        return np.full((int(max(n_boot, 0)),), np.nan)
    if n_units == 1:  # one unit has no sampling distribution: no interval (n/a), never [x, x]
        idx = np.zeros((1, 1) if vectorized else 1, int)
        v = np.asarray(stat(idx), float)
        v = v[..., 0] if vectorized else v
        return np.full(v.shape + (int(n_boot),), np.nan)
    if vectorized:

        def call(idx, axis=-1):
            idx = np.asarray(idx, int)
            if idx.ndim == 1:  # scipy's own call on the sample itself
                return np.asarray(stat(idx[None]), float)[..., 0]
            return np.asarray(stat(idx.reshape(-1, n_units)), float)
    else:

        def call(idx):
            return np.asarray(stat(np.asarray(idx, int)), float)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # nan statistics and degenerate draws are handled below
        res = bootstrap(
            (np.arange(n_units),),
            call,
            n_resamples=int(n_boot),
            vectorized=vectorized,
            paired=False,
            method="percentile",
            random_state=np.random.default_rng(seed),
        )
    return np.asarray(res.bootstrap_distribution, float)


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Percentile interval of one statistic's bootstrap values, nan-aware (see the module)."""
    v = np.asarray(values, float).ravel()
    ok = v[np.isfinite(v)]
    if len(ok) < max(2, len(v) // 2):
        return float("nan"), float("nan")
    a = (1 - level) / 2
    return float(np.quantile(ok, a)), float(np.quantile(ok, 1 - a))


def interval_text(lo: float, hi: float, digits: int = 2) -> str:
    """``[lo, hi]`` with signs, as every report table prints an interval; ``n/a`` when undefined."""
    return f"[{lo:+.{digits}f}, {hi:+.{digits}f}]" if np.isfinite(lo) else "n/a"


def bootstrap_interval(
    stat: Callable[[np.ndarray], float], n_units: int, n_boot: int = 1000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile interval of a scalar ``stat(indices)`` over resamples of ``n_units`` units."""
    return percentile_interval(resample_distribution(stat, n_units, n_boot, seed), level)


def hierarchical_draws(
    stat: Callable[[np.ndarray, np.ndarray], object], groups, n_units: int, n_boot: int = 1000, seed: int = 0
) -> np.ndarray:
    """(..., n_boot) values of ``stat(members, units)`` where each resample draws groups with
    replacement, then members within each drawn group with replacement, and ``n_units``
    independent units (conditions) with replacement.

    For statistics over checkpoints that are not independent (the epochs of one training run):
    ``groups`` (N,) labels each member with its run, so a run counts once however many of its
    checkpoints there are. scipy has no nested resampling; this is the one place it is written.
    """
    labels = np.asarray(groups)
    uniq = list(dict.fromkeys(labels.tolist()))
    members_of = [np.flatnonzero(labels == g) for g in uniq]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(int(n_boot)):
        picked = rng.integers(0, len(uniq), len(uniq))
        members = np.concatenate([rng.choice(members_of[g], len(members_of[g]), replace=True) for g in picked])
        units = rng.integers(0, n_units, n_units)
        out.append(np.asarray(stat(members, units), float))
    return np.moveaxis(np.array(out), 0, -1)
