"""How sure is a correlation between reconstruction and planning utility?

Across checkpoints: Spearman and Kendall rank correlation between a reconstruction metric and a
utility (benefit recovered), each with a bootstrap 95 % interval that resamples *conditions*
(the unit of independent data): every resample recomputes each checkpoint's metric and utility on
the drawn conditions and then the correlation. Within one checkpoint (the per-condition view):
does a worse-reconstructed condition plan worse? Rank correlation across conditions between the
metric and the energy regret against ``cfd``.

Pure functions on numpy arrays (the Frechet distance's statistic on features); scipy does the rank
statistics and the resampling (``evaluation.report.bootstrap``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.stats import kendalltau, spearmanr

from evaluation.report.bootstrap import bootstrap_interval

METHODS = ("spearman", "kendall")
SET_STATISTIC_BOOTSTRAP = 200  # resamples for the Frechet distance's interval


def rank_correlation(x: Sequence[float], y: Sequence[float], method: str = "spearman") -> float:
    """Spearman's rho or Kendall's tau-b over the finite pairs; nan below 3 pairs or when either
    side is constant."""
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return float("nan")
    f = spearmanr if method == "spearman" else kendalltau
    return float(f(x[ok], y[ok]).statistic)


@dataclass(frozen=True)
class Correlation:
    """A rank correlation across checkpoints with its bootstrap interval."""

    metric: str
    utility: str
    method: str
    value: float
    low: float
    high: float
    n_checkpoints: int
    n_conditions: int


@dataclass
class SweepData:
    """Per-condition quantities of C held-out conditions for N checkpoints.

    recon: {metric: (N, C)} per-condition reconstruction scores (mean over conditions is the
    checkpoint's score); features: {"fd": (real (N, C, F), fake (N, C, F))} for set statistics;
    gain, cfd_gain: {utility: (N, C)} sums over a condition's trajectories of
    M_current - M_surrogate and of M_current - M_cfd (benefit recovered = sum gain / sum cfd_gain);
    regret: (N, C) energy of the surrogate's paths above cfd's, % of cfd's.
    """

    names: list[str]
    recon: dict[str, np.ndarray]
    features: dict[str, tuple[np.ndarray, np.ndarray]]
    gain: dict[str, np.ndarray]
    cfd_gain: dict[str, np.ndarray]
    regret: np.ndarray
    runs: list[str] | None = None  # (N,) the training run of each checkpoint, for nested resampling

    @property
    def n_conditions(self) -> int:
        return self.regret.shape[1]

    def metric_values(self, metric: str, idx: np.ndarray | None = None) -> np.ndarray:
        """(N,) the metric per checkpoint over conditions ``idx`` (all when None)."""
        idx = np.arange(self.n_conditions) if idx is None else idx
        if metric in self.features:
            from evaluation.score.reconstruction import frechet_distance

            real, fake = self.features[metric]
            return np.array([frechet_distance(real[n, idx], fake[n, idx]) for n in range(len(self.names))])
        return np.nanmean(self.recon[metric][:, idx], axis=1)

    def utility_values(self, utility: str, idx: np.ndarray | None = None) -> np.ndarray:
        """(N,) benefit recovered (%) per checkpoint over conditions ``idx``."""
        idx = np.arange(self.n_conditions) if idx is None else idx
        den = self.cfd_gain[utility][:, idx].sum(1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, 100 * self.gain[utility][:, idx].sum(1) / den, np.nan)


def across_checkpoints(
    data: SweepData, metric: str, utility: str, method: str = "spearman", n_boot: int = 1000, seed: int = 0
) -> Correlation:
    """Rank correlation across checkpoints of ``metric`` with ``utility``, bootstrap over conditions."""

    def stat(idx):
        return rank_correlation(data.metric_values(metric, idx), data.utility_values(utility, idx), method)

    value = stat(np.arange(data.n_conditions))
    # a set statistic (Frechet distance) costs one matrix square root per checkpoint and resample
    n = min(n_boot, SET_STATISTIC_BOOTSTRAP) if metric in data.features else n_boot
    lo, hi = (
        bootstrap_interval(stat, data.n_conditions, n, seed=seed)
        if np.isfinite(value)
        else (float("nan"), float("nan"))
    )
    return Correlation(metric, utility, method, value, lo, hi, len(data.names), data.n_conditions)


def run_resampled(
    data: SweepData, metrics: Sequence[str], utility: str, method: str = "spearman", n_boot: int = 1000, seed: int = 0
) -> np.ndarray:
    """(len(metrics), n_boot) rank correlations of each metric with ``utility`` under nested
    resampling (runs, checkpoints within runs, conditions), paired across metrics: the same draws
    for every metric, so differences between metrics have honest intervals. Set statistics (the
    Frechet distance) are left out (nan)."""
    from evaluation.report.bootstrap import hierarchical_draws

    runs = data.runs or list(data.names)

    def stat(members, units):
        u = data.utility_values(utility, units)[members]
        return [
            np.nan
            if k in data.features
            else rank_correlation(np.nanmean(data.recon[k][:, units], axis=1)[members], u, method)
            for k in metrics
        ]

    return hierarchical_draws(stat, runs, data.n_conditions, n_boot, seed).reshape(len(metrics), -1)


def within_checkpoints(data: SweepData, metric: str, method: str = "spearman") -> np.ndarray:
    """(N,) per checkpoint: rank correlation across conditions of the per-condition ``metric``
    with the per-condition energy regret (positive for an error metric: worse fields, worse paths)."""
    if metric in data.features:
        return np.full(len(data.names), np.nan)
    return np.array([rank_correlation(data.recon[metric][n], data.regret[n], method) for n in range(len(data.names))])
