"""The bad cases, not the average: the tail of each row's regret over its trajectories.

Regret of a trajectory = (true energy of the row's route - ``cfd``'s from the same start) /
``cfd``'s, in %; 0 for a route as good as the optimum, never negative for a collision-free one
(``cfd`` is the exact optimum on the truth). Per angle bin and row, over the collision-free
trajectories of the bin: the mean, the 90th percentile (VaR 90) and the conditional value at risk
CVaR 90 (the mean of the worst 10 % of trajectories, Rockafellar & Uryasev 2000), each with a
bootstrap interval over conditions. A cautious user compares rows on CVaR: a row with a better mean
can still have the worse bad day.
"""

from __future__ import annotations

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.bootstrap import bootstrap_interval, interval_text
from evaluation.report.table import Table

TAIL = 0.9


def regret_percent(agg: Aggregate, row: str, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(regret %, collision-free) per trajectory, both (n, K), of ``row`` over ``mask``."""
    cfd = agg.values("cfd", "energy_j", mask)
    return 100 * (agg.values(row, "energy_j", mask) - cfd) / cfd, agg.valid(row, mask)


def cvar(values: np.ndarray, level: float = TAIL) -> float:
    """Mean of the values at or above their ``level`` quantile (nan for none)."""
    v = np.asarray(values, float).ravel()
    if v.size == 0:
        return float("nan")
    return float(v[v >= np.quantile(v, level)].mean())


def tail_statistics(regret: np.ndarray, ok: np.ndarray, level: float = TAIL) -> tuple[float, float, float]:
    """(mean, VaR, CVaR) of the collision-free regrets."""
    v = regret[ok]
    if v.size == 0:
        return float("nan"), float("nan"), float("nan")
    return float(v.mean()), float(np.quantile(v, level)), cvar(v, level)


def regret_tail_table(
    agg: Aggregate, label: str, n_boot: int = 1000, seed: int = 0, level: float = TAIL
) -> Table | None:
    """Per field row and angle bin: mean regret, VaR and CVaR at ``level`` with 95 % intervals
    (conditions resampled). None when there is no field row."""
    from evaluation.score.sources import TRAJECTORY

    rows = [r for r in agg.surrogates() if agg.kind[r] != TRAJECTORY]
    if not rows:
        return None
    pc = f"{100 * level:g}"
    t = Table(
        f"Regret on {label} conditions: true energy above cfd's from the same start (%), "
        f"collision-free trajectories; mean, {pc}th percentile (VaR) and CVaR {pc} (mean "
        f"of the worst {100 - 100 * level:g} %), 95 % intervals over conditions ({n_boot} "
        "resamples)",
        [
            "row",
            "angle",
            "conditions",
            "trajectories",
            "mean regret %",
            f"VaR {pc} %",
            f"CVaR {pc} %",
            f"CVaR {pc} 95 % interval",
        ],
    )
    bins = [(agg.bins.angle_label(ai), agg.bin_mask(None, ai)) for ai in range(agg.bins.shape[1])]
    for row in rows:
        for lab, m in [*bins, ("all angles", agg.bin_mask(None, None))]:
            if not m.any():
                continue
            reg, ok = regret_percent(agg, row, m)
            mean, var, cv = tail_statistics(reg, ok, level)
            lo, hi = (
                bootstrap_interval(
                    lambda idx: tail_statistics(reg[idx], ok[idx], level)[2], len(reg), n_boot, seed=seed
                )
                if np.isfinite(cv) and len(reg) > 1
                else (np.nan, np.nan)
            )
            t.rows.append([row, lab, int(m.sum()), int(ok.sum()), mean, var, cv, interval_text(lo, hi)])
    return t
