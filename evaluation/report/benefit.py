"""Benefit recovered, (M_current - M_surrogate) / (M_current - M_cfd), and its noise rules."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.score.sources import REFERENCE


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


def benefit_recovered(
    current: np.ndarray,
    cfd: np.ndarray,
    surrogate: np.ndarray,
    noise_sigmas: float = 2.0,
    tie_spread: float = 0.0,
    lower_is_better: bool = True,
) -> Benefit:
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
        return Benefit(
            float("nan"), False, f"CFD benefit {denom:.3g} within the current tie-break spread ({tie_spread:.3g})"
        )
    return Benefit(float(ds.mean() / denom), True)


BENEFIT_METRICS = ("energy_j", "high_velocity_cells")


def tie_break_means(agg: Aggregate, metric: str, mask: np.ndarray) -> np.ndarray:
    """(S,) mean of ``metric`` for ``current`` under each of its S random tie-breaks over the
    trajectories of ``mask``; empty when none were run."""
    arr = tie_break_array(agg, metric, mask)
    return np.zeros(0) if arr is None else arr.mean(axis=(0, 2))


def tie_break_array(agg: Aggregate, metric: str, mask: np.ndarray) -> np.ndarray | None:
    """(n, S, K) ``metric`` of ``current`` under its S random tie-breaks, or None when not run."""
    conds = [c for c, k in zip(agg.conditions, mask) if k]
    arrays = [agg.by[REFERENCE][c].tie_breaks(metric) for c in conds]
    if not conds or any(a is None for a in arrays):
        return None
    return np.array(arrays, float)


@dataclass(frozen=True)
class BenefitArrays:
    """One row's per-trajectory arrays over the conditions of a mask, for resampling.

    cur, cfd, sur: (n, K) ``metric`` of current, cfd and the row on the same starts; ok: (n, K)
    collision-free trajectories of the row; tie: (n, S, K) current's random tie-breaks or None.
    """

    cur: np.ndarray
    cfd: np.ndarray
    sur: np.ndarray
    ok: np.ndarray
    tie: np.ndarray | None

    @classmethod
    def of(cls, agg: Aggregate, planner: str, metric: str, mask: np.ndarray) -> "BenefitArrays":
        vals = [agg.values(p, metric, mask) for p in ("current", "cfd", planner)]
        return cls(*vals, agg.valid(planner, mask), tie_break_array(agg, metric, mask))

    def benefit(self, conditions: np.ndarray | None = None, starts: np.ndarray | None = None) -> Benefit:
        """Benefit recovered on all conditions, or on the drawn ``conditions`` (m,) and, per drawn
        condition, the drawn ``starts`` (m, K) (a resample)."""
        cur, cfd, sur, ok, tie = self.cur, self.cfd, self.sur, self.ok, self.tie
        if conditions is not None:
            rows = np.asarray(conditions)[:, None]
            cols = np.asarray(starts) if starts is not None else np.arange(cur.shape[1])[None]
            cur, cfd, sur, ok = cur[rows, cols], cfd[rows, cols], sur[rows, cols], ok[rows, cols]
            tie = None if tie is None else tie.transpose(0, 2, 1)[rows, cols].transpose(0, 2, 1)
        spread = 0.0
        if tie is not None and tie.shape[1] > 1 and ok.any():
            spread = float(np.ptp([tie[:, s][ok].mean() for s in range(tie.shape[1])]))
        return benefit_recovered(cur[ok], cfd[ok], sur[ok], tie_spread=spread)


def bin_benefit(agg: Aggregate, planner: str, metric: str, mask: np.ndarray) -> Benefit:
    """Benefit recovered by ``planner`` over the collision-free trajectories of ``mask``, with
    the start-sampling and tie-break noise rules."""
    return BenefitArrays.of(agg, planner, metric, mask).benefit()


def benefit_draws(arrays: list[BenefitArrays], n_boot: int = 1000, seed: int = 0, statistic=None) -> np.ndarray:
    """(len(arrays), n_boot) bootstrap values of each row's benefit recovered (%, nan where
    undefined), paired: every resample draws the same conditions, and within each drawn
    condition the same starts, for every row (and so for ``current`` and ``cfd``).

    All resamples at once (:func:`batched_benefit`): the same values as :meth:`BenefitArrays.benefit`
    per resample to summation order (tested), 115 000 calls of it took 23 s of a 19-checkpoint
    report. ``statistic``: another batched statistic of the same resamples (default
    :func:`batched_benefit`; :func:`batched_change` for the path approximators)."""
    import zlib

    from evaluation.report.bootstrap import resample_distribution

    n, K = arrays[0].cur.shape

    def stat(idx):  # idx (B, n): B resamples of the conditions
        # the starts' draw is a function of the conditions' draw: the same for every row
        starts = np.stack(
            [
                np.random.default_rng(zlib.crc32(np.asarray(r, np.int64).tobytes())).integers(0, K, (len(r), K))
                for r in idx
            ]
        )
        return np.stack([100 * (statistic or batched_benefit)(a, idx, starts) for a in arrays])

    return resample_distribution(stat, n, n_boot, seed, vectorized=True).reshape(len(arrays), -1)


def batched_benefit(
    a: BenefitArrays, conditions: np.ndarray, starts: np.ndarray, noise_sigmas: float = 2.0
) -> np.ndarray:
    """(B,) benefit recovered (fraction, nan where undefined) of B resamples at once: drawn
    ``conditions`` (B, m) and, per drawn condition, drawn ``starts`` (B, m, K); the rules of
    :func:`benefit_recovered` (lower is better) with :meth:`BenefitArrays.benefit`'s tie spread."""
    rows = np.asarray(conditions)[..., None]
    cols = np.asarray(starts)
    ok = a.ok[rows, cols]
    n_ok = ok.sum((1, 2))
    safe_n = np.maximum(n_ok, 1)
    d = np.where(ok, a.cur[rows, cols] - a.cfd[rows, cols], 0.0)
    ds = np.where(ok, a.cur[rows, cols] - a.sur[rows, cols], 0.0)
    denom = d.sum((1, 2)) / safe_n
    var = np.where(ok, (d - denom[:, None, None]) ** 2, 0.0).sum((1, 2)) / np.maximum(n_ok - 1, 1)
    se = np.where(n_ok > 1, np.sqrt(var) / np.sqrt(safe_n), 0.0)
    spread = np.zeros(len(n_ok))
    if a.tie is not None and a.tie.shape[1] > 1:
        tie = a.tie[rows, :, cols]  # (B, m, K, S)
        means = np.where(ok[..., None], tie, 0.0).sum((1, 2)) / safe_n[:, None]
        spread = np.where(n_ok > 0, np.ptp(means, axis=1), 0.0)
    defined = (n_ok > 0) & (denom > 0) & (denom > noise_sigmas * se) & (denom > spread)
    return np.where(defined, ds.sum((1, 2)) / safe_n / np.where(defined, denom, 1.0), np.nan)


def change_against_current(a: BenefitArrays) -> float:
    """The row's mean ``metric`` over its collision-free trajectories against ``current``'s on
    the same starts, as a fraction (+0.10: 10 % more energy than ``current``); nan when none is
    collision-free. The figure the paper reports for its path approximators (CFD_NN: +9.96 to
    +13.22 % energy), where a benefit recovered of minus hundreds of percent says the same less
    readably."""
    return float(
        batched_change(
            a, np.arange(a.cur.shape[0])[None], np.tile(np.arange(a.cur.shape[1]), (a.cur.shape[0], 1))[None]
        )[0]
    )


def batched_change(a: BenefitArrays, conditions: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """(B,) :func:`change_against_current` of B resamples (``conditions`` (B, m), ``starts``
    (B, m, K), as :func:`batched_benefit`)."""
    rows = np.asarray(conditions)[..., None]
    cols = np.asarray(starts)
    ok = a.ok[rows, cols]
    cur = np.where(ok, a.cur[rows, cols], 0.0).sum((1, 2))
    sur = np.where(ok, a.sur[rows, cols], 0.0).sum((1, 2))
    return np.where(cur > 0, (sur - cur) / np.where(cur > 0, cur, 1.0), np.nan)
