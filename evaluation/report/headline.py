"""The report's lead table, and paired comparisons: held-out benefit with 95 % intervals.

One line per surrogate row (path approximators below a rule), one column per angle bin and one
for all angles; each cell is the energy benefit recovered with its paired bootstrap interval
(conditions resampled, and starts within them; the same draws for ``current``, ``cfd`` and
every row), e.g. ``89.1 % [85.2, 92.4]``.
"""

from __future__ import annotations

import itertools

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.benefit import BenefitArrays, batched_change, benefit_draws, change_against_current
from evaluation.report.bootstrap import interval_text, percentile_interval
from evaluation.report.table import Table
from evaluation.score.sources import TRAJECTORY

RULE = "— reference path approximators —"
MAX_ALL_PAIRS = 6  # up to this many rows every pair is compared; above it, each row against the best


def fmt_interval(value: float, lo: float, hi: float, n_conditions: int | None = None) -> str:
    if not np.isfinite(value):
        return "n/a"
    # a defined value without an interval: one condition has no sampling distribution; with more,
    # the benefit was undefined (noise rule) in over half the resamples
    why = "one condition" if n_conditions == 1 else "undefined in most resamples"
    iv = f" [{lo:.1f}, {hi:.1f}]" if np.isfinite(lo) else f" [n/a: {why}]"
    return f"{value:.1f} %" + iv


def fmt_change(value: float, lo: float, hi: float, collided: float) -> str:
    """A path approximator's cell: energy against ``current`` (+: more) and its collision share."""
    if not np.isfinite(value):
        return f"n/a ({collided:.0f} % collide)"
    iv = f" [{lo:+.1f}, {hi:+.1f}]" if np.isfinite(lo) else ""
    return f"energy vs current {100 * value:+.1f} %{iv}; {collided:.0f} % collide"


def change_with_intervals(
    agg: Aggregate, rows: list[str], mask: np.ndarray, metric: str = "energy_j", n_boot: int = 1000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(values (N,) fraction, draws (N, n_boot) %) of the rows' ``metric`` against ``current``
    over ``mask``, on the benefit's paired resamples."""
    arrays = [BenefitArrays.of(agg, r, metric, mask) for r in rows]
    return np.array([change_against_current(a) for a in arrays]), benefit_draws(
        arrays, n_boot, seed, statistic=batched_change
    )


def _columns(agg: Aggregate) -> list[tuple[str, np.ndarray]]:
    cols = [(agg.bins.angle_label(ai), agg.bin_mask(None, ai)) for ai in range(agg.bins.shape[1])]
    return [(lab, m) for lab, m in cols if m.any()] + [("all angles", agg.bin_mask(None, None))]


def _ordered_rows(agg: Aggregate) -> tuple[list[str], list[str]]:
    rows = agg.surrogates()
    return [r for r in rows if agg.kind[r] != TRAJECTORY], [r for r in rows if agg.kind[r] == TRAJECTORY]


def benefit_with_intervals(
    agg: Aggregate, rows: list[str], mask: np.ndarray, metric: str = "energy_j", n_boot: int = 1000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(values (N,), draws (N, n_boot)) of the rows' benefit recovered (%) over ``mask``."""
    arrays = [BenefitArrays.of(agg, r, metric, mask) for r in rows]
    values = np.array([100 * b.value if b.defined else np.nan for b in (a.benefit() for a in arrays)])
    return values, benefit_draws(arrays, n_boot, seed)


def headline_interval_table(
    agg: Aggregate, label: str, n_boot: int = 1000, seed: int = 0, trust: dict | None = None
) -> Table:
    """The lead table of summary.md (see the module); ``trust`` (row -> :class:`evaluation.report.trust.Trust`)
    adds a last column, the conditions where the row's calibrated interval clears ``current``."""
    fields, trajectories = _ordered_rows(agg)
    cols = _columns(agg)
    t = Table(
        f"Energy benefit recovered on {label} conditions, % [95 % interval: {n_boot} "
        "paired bootstrap resamples of conditions and of starts within them]; n/a: "
        "undefined (noise rule)",
        ["row"]
        + [f"{lab} ({int(m.sum())} cond.)" for lab, m in cols]
        + (["trust (calibrated bound below current)"] if trust else []),
    )
    cells = {r: [] for r in fields + trajectories}
    for _, m in cols:
        if fields:
            values, draws = benefit_with_intervals(agg, fields, m, n_boot=n_boot, seed=seed)
            for r, v, d in zip(fields, values, draws):
                cells[r].append(fmt_interval(v, *percentile_interval(d), n_conditions=int(m.sum())))
        if trajectories:
            values, draws = change_with_intervals(agg, trajectories, m, n_boot=n_boot, seed=seed)
            for r, v, d in zip(trajectories, values, draws):
                collided = 100 * float((~agg.valid(r, m)).mean())
                cells[r].append(fmt_change(v, *percentile_interval(d), collided))
    for r in fields:
        t.rows.append([r] + cells[r] + ([trust[r].summary() if r in trust else ""] if trust else []))
    if trajectories:
        # a path approximator is rarely near cfd: its energy against current's reads better than
        # a benefit recovered of minus thousands of percent (the paper's own figure for CFD_NN)
        t.rows.append(
            [RULE + " energy vs current (collision-free trajectories, 95 % interval) and collision share"]
            + [""] * (len(cols) + bool(trust))
        )
        for r in trajectories:
            t.rows.append([r] + cells[r] + ([""] if trust else []))
    return t


def paired_difference_table(agg: Aggregate, label: str, n_boot: int = 1000, seed: int = 0) -> Table | None:
    """Differences in energy benefit recovered (all angles) between field rows, with paired
    intervals: every pair up to ``MAX_ALL_PAIRS`` rows, else each row against the best."""
    rows, _ = _ordered_rows(agg)
    if len(rows) < 2:
        return None
    values, draws = benefit_with_intervals(agg, rows, agg.bin_mask(None, None), n_boot=n_boot, seed=seed)
    if len(rows) <= MAX_ALL_PAIRS:
        pairs = list(itertools.combinations(range(len(rows)), 2))
    else:
        best = int(np.nanargmax(values)) if np.isfinite(values).any() else 0
        pairs = [(best, j) for j in range(len(rows)) if j != best]
    t = Table(
        f"Paired differences of energy benefit recovered, all angles, {label} conditions "
        f"(percentage points; 95 % interval over the same {n_boot} resamples; an interval "
        "excluding 0 is a difference beyond condition and start noise)",
        ["row A", "row B", "A - B", "95 % interval", "beyond noise"],
    )
    for i, j in pairs:
        lo, hi = percentile_interval(draws[i] - draws[j])
        t.rows.append(
            [
                rows[i],
                rows[j],
                float(values[i] - values[j]),
                interval_text(lo, hi, 1),
                "yes" if np.isfinite(lo) and (lo > 0 or hi < 0) else "no",
            ]
        )
    return t
