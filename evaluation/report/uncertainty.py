"""Does an ensemble know where it is unsure? Its spread against its regret on the truth.

For every trajectory of an ensemble row: the spread of the chosen path's energy over the M
members (width of the members' 90 % range, q05 to q95, as % of their mean) and its regret (true
energy minus the ``cfd`` energy from the same start, as % of the latter). Spearman's rho
between the two over trajectories and over conditions (condition means), and the coverage: the
share of trajectories whose true energy lies inside the members' 90 % range. Beside it the same
Spearman for the members' standard deviation (% of their mean), the scale the calibrated
interval multiplies by its q (:mod:`evaluation.report.conformal`): with two members the two
spreads rank alike; with more, the range follows the extreme members and the deviation all.
"""

from __future__ import annotations

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.bootstrap import bootstrap_interval, interval_text
from evaluation.report.conformal import centre_and_scale
from evaluation.report.correlation import rank_correlation
from evaluation.report.table import Table

RANGE = (0.05, 0.95)


def spread_and_regret(agg: Aggregate, planner: str, mask: np.ndarray | None = None) -> dict[str, np.ndarray] | None:
    """(n, K) arrays of an ensemble row: spread % (90 % range), scale % (standard deviation),
    regret %, and whether the truth is covered by the range."""
    got = member_energies(agg, planner, mask)
    if got is None:
        return None
    members, true = got  # (n, M, K), (n, K)
    lo, hi = np.quantile(members, RANGE[0], axis=1), np.quantile(members, RANGE[1], axis=1)
    cfd = np.array([agg.by["cfd"][c].energy_j for c in _conditions(agg, mask)], float)
    centre, scale = centre_and_scale(members)
    return {
        "spread": 100 * (hi - lo) / members.mean(1),
        "scale": 100 * scale / centre,
        "regret": 100 * (true - cfd) / cfd,
        "covered": (true >= lo) & (true <= hi),
        "members": np.full(len(true), members.shape[1]),
    }


def _conditions(agg: Aggregate, mask: np.ndarray | None) -> list[int]:
    return [c for c, k in zip(agg.conditions, mask if mask is not None else np.ones(len(agg.conditions), bool)) if k]


def uncertainty_table(agg: Aggregate, label: str, n_boot: int = 1000, seed: int = 0) -> Table | None:
    found = {p: d for p in agg.surrogates() if (d := spread_and_regret(agg, p)) is not None}
    if not found:
        return None
    t = Table(
        f"Ensemble spread against regret on {label} conditions: spread = width of the "
        "members' 90 % range of the chosen path's energy (% of their mean); regret = "
        "true energy above cfd's from the same start (%); Spearman with a 95 % interval "
        f"over conditions ({n_boot} resamples); coverage = true energy inside the "
        "members' 90 % range",
        [
            "row",
            "members",
            "trajectories",
            "Spearman, trajectories",
            "Spearman, conditions",
            "95 % interval (conditions)",
            "Spearman, conditions (standard deviation)",
            "95 % interval (standard deviation)",
            "coverage %",
            "mean spread %",
            "mean regret %",
        ],
    )
    for p, d in found.items():
        cr = d["regret"].mean(1)
        by_spread = [_condition_rank_correlation(d[k].mean(1), cr, n_boot, seed) for k in ("spread", "scale")]
        t.rows.append(
            [
                p,
                int(d["members"][0]),
                int(d["spread"].size),
                rank_correlation(d["spread"].ravel(), d["regret"].ravel()),
                *by_spread[0],
                *by_spread[1],
                100 * float(d["covered"].mean()),
                float(d["spread"].mean()),
                float(d["regret"].mean()),
            ]
        )
    return t


def uncertainty_bin_table(agg: Aggregate, label: str, n_boot: int = 1000, seed: int = 0) -> Table | None:
    """The spread-regret Spearman over conditions within each angle bin (10-20 conditions a bin
    here: wide intervals), for the members' 90 % range and their standard deviation."""
    found = {p: d for p in agg.surrogates() if (d := spread_and_regret(agg, p)) is not None}
    if not found:
        return None
    nb = agg.bins.shape[1]
    t = Table(
        f"Ensemble spread against regret per angle bin on {label} conditions: Spearman "
        "over the bin's conditions of the members' 90 % range (and of their standard "
        "deviation) against the regret, each with a 95 % interval over those conditions "
        f"({n_boot} resamples)",
        ["row", "spread", *(f"{agg.bins.angle_label(ai)} ({int((agg.abin == ai).sum())} cond.)" for ai in range(nb))],
    )
    for p, d in found.items():
        cr = d["regret"].mean(1)
        for key, what in (("spread", "90 % range"), ("scale", "standard deviation")):
            cells = []
            for ai in range(nb):
                m = agg.abin == ai
                rho, iv = (
                    _condition_rank_correlation(d[key].mean(1)[m], cr[m], n_boot, seed)
                    if m.sum() >= 3
                    else (np.nan, "")
                )
                cells.append(f"{rho:+.2f} {iv}" if np.isfinite(rho) else "n/a")
            t.rows.append([p, what, *cells])
    return t


def _condition_rank_correlation(x: np.ndarray, y: np.ndarray, n_boot: int, seed: int) -> tuple[float, str]:
    """Spearman of condition means with its 95 % bootstrap interval over conditions (text)."""
    rho = rank_correlation(x, y)
    lo, hi = (
        bootstrap_interval(lambda idx: rank_correlation(x[idx], y[idx]), len(x), n_boot, seed=seed)
        if np.isfinite(rho)
        else (np.nan, np.nan)
    )
    return rho, interval_text(lo, hi)


def member_energies(
    agg: Aggregate, planner: str, mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """(members (n, M, K) J, true energy (n, K) J) of an ensemble row over the aggregate's
    conditions (those of ``mask``), or None when the row has no member energies."""
    if planner not in agg.by:
        return None
    recs = [agg.by[planner][c] for c in _conditions(agg, mask)]
    if not recs or any(r.member_energy_j is None for r in recs):
        return None
    return np.array([r.member_energy_j for r in recs], float), np.array([r.energy_j for r in recs], float)


def calibrated_coverage_table(
    calibration: Aggregate, held_out: Aggregate, level: float = 0.9, n_boot: int = 1000, seed: int = 0
) -> Table | None:
    """Split-conformal intervals (:mod:`evaluation.report.conformal`) fitted on ``calibration``
    (the validation conditions) and their coverage on ``held_out``, per angle bin with a 95 %
    interval over conditions, and in the bottom and top quarter of the spread. None when no
    ensemble row has member energies on both."""
    from evaluation.report.conformal import covered, fit_scale, normalised_residuals

    rows = []
    for p in held_out.surrogates():
        cal, held = member_energies(calibration, p), member_energies(held_out, p)
        if cal is None or held is None:
            continue
        c, s = centre_and_scale(cal[0])
        hc, hs = centre_and_scale(held[0])
        cal_res = normalised_residuals(c, s, cal[1])
        scale = fit_scale(cal_res, level)
        hit = covered(scale, hc, hs, held[1])  # (n, K)
        rows.append(_coverage_row(p, f"{scale.quantile:.3g}", scale.n_calibration, hit, hs, held_out, n_boot, seed))
        # Mondrian (group-conditional) split conformal: one q per angle bin, each fitted on that
        # bin's validation trajectories only, so each bin's coverage holds on its own (Vovk et al.
        # 2005, ch. 4): the bin of a condition is known before its truth is
        nb = held_out.bins.shape[1]
        if nb > 1 and all((calibration.abin == ai).any() for ai in range(nb)):
            qs = [fit_scale(cal_res[calibration.abin == ai], level) for ai in range(nb)]
            hit_b = np.zeros_like(hit)
            for ai in range(nb):
                m = held_out.abin == ai
                hit_b[m] = covered(qs[ai], hc[m], hs[m], held[1][m])
            rows.append(
                _coverage_row(
                    f"{p} (q per angle bin)",
                    " / ".join(f"{q.quantile:.3g}" for q in qs),
                    sum(q.n_calibration for q in qs),
                    hit_b,
                    hs,
                    held_out,
                    n_boot,
                    seed,
                )
            )
    if not rows:
        return None
    bins = [held_out.bins.angle_label(ai) for ai in range(held_out.bins.shape[1])]
    t = Table(
        f"Calibrated {100 * level:g} % intervals of the chosen route's true energy (split "
        "conformal: members' mean +- q x their standard deviation, q fitted on the "
        "validation conditions' trajectories), coverage on the held-out conditions with "
        f"95 % intervals over conditions ({n_boot} resamples), and in the bottom / top "
        "quarter of the spread",
        [
            "row",
            "q (per angle bin: one per bin)",
            "calibration trajectories",
            *bins,
            "all angles",
            "coverage %, lowest-spread quarter",
            "coverage %, highest-spread quarter",
        ],
    )
    t.rows = rows
    return t


def _coverage_row(
    name: str, q_text: str, n_cal: int, hit: np.ndarray, spread: np.ndarray, held_out: Aggregate, n_boot: int, seed: int
) -> list:
    """One row of the calibrated-coverage table: held-out coverage per angle bin and overall with
    95 % intervals over conditions, then in the bottom / top quarter of the spread."""
    from evaluation.report.conformal import spread_quartile_coverage

    cells = []
    for ai in range(held_out.bins.shape[1]):
        m = held_out.abin == ai
        if not m.any():
            cells.append("no conditions")
            continue
        h = hit[m].mean(1)
        lo, hi = bootstrap_interval(lambda idx: float(h[idx].mean()), len(h), n_boot, seed=seed)
        cells.append(f"{100 * h.mean():.1f} % {interval_text(100 * lo, 100 * hi, 1)} ({int(m.sum())} cond.)")
    per = hit.mean(1)
    lo, hi = bootstrap_interval(lambda idx: float(per[idx].mean()), len(per), n_boot, seed=seed)
    bottom, top = spread_quartile_coverage(hit, spread)
    return [
        name,
        q_text,
        n_cal,
        *cells,
        f"{100 * per.mean():.1f} % {interval_text(100 * lo, 100 * hi, 1)}",
        bottom,
        top,
    ]
