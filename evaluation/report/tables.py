"""The paper's tables (Tables 5-10) built from an :class:`Aggregate` of cached records."""

from __future__ import annotations

from dataclasses import fields
from typing import Sequence

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.benefit import BENEFIT_METRICS, Benefit, bin_benefit, cfd_change, pct, tie_break_means
from evaluation.report.table import Table
from evaluation.score.records import Record
from evaluation.score.sources import PAPER_ASTAR
from planning.metrics import PathMetrics

# every per-path figure the planner reports, in PathMetrics' order (collision is a share, tabled apart)
METRICS = tuple(f.name for f in fields(PathMetrics) if f.name != "collision")
METRIC_LABELS = {
    "energy_j": "Energy (J)",
    "length_m": "Length (m)",
    "high_velocity_cells": "High-velocity cells",
    "turbulent_cells": "Turbulent cells",
    "search_seconds": "Search time (s, all starts)",
}


def trajectory_rows(records: Sequence[Record]) -> list[dict]:
    """One row per (condition, planner, start), with the condition's split for that planner
    (``train``, ``val``, ``test`` or ``unseen``) and whether the trajectory collided."""
    rows = []
    for r in records:
        for k in range(r.n_starts):
            rows.append(
                {
                    "condition": r.index,
                    "speed": r.speed,
                    "angle": r.angle,
                    "split": r.split,
                    "planner": r.planner,
                    "start": k,
                    "start_i": int(r.starts[k][0]),
                    "start_j": int(r.starts[k][1]),
                    "start_k": int(r.starts[k][2]),
                    **{m: r.per_start(m)[k].item() for m in METRICS},
                    "collision": bool(r.collision[k]),
                    "planned_cost_j": float(r.planned_cost_j[k]),
                    "search_seconds_condition": r.search_seconds,
                    "field_seconds": r.field_seconds,
                }
            )
    return rows


def metric_table(agg: Aggregate, metric: str) -> Table:
    """Per bin and planner: mean ± std over collision-free trajectories (with their count when a
    row can collide) and the % change against ``current`` on the same starts."""
    planners = agg.planners
    cols = (
        ["speed", "angle", "conditions"]
        + [f"{p} mean ± std" for p in planners]
        + [f"{p} % vs current" for p in planners if p != "current"]
    )
    t = Table(
        f"{METRIC_LABELS[metric]} per bin (ground-truth field; colliding trajectories left out, count shown)", cols
    )
    for si, ai, m in agg.cells():
        row = [agg.bins.speed_label(si), agg.bins.angle_label(ai), int(m.sum())]
        cur = agg.values("current", metric, m)
        pcts = []
        for p in planners:
            vals, ok = agg.values(p, metric, m), agg.valid(p, m)
            if metric == "search_seconds":
                row.append(f"{vals.mean():.4g} ± {vals.std():.3g}")
                pcts.append(pct(vals.mean(), cur.mean()))
                continue
            v = vals[ok]
            cell = f"{v.mean():.4g} ± {v.std():.3g}" if v.size else "all collide"
            if agg.can_collide(p):
                cell += f" (n = {v.size} / {ok.size})"
            row.append(cell)
            pcts.append(pct(v.mean(), cur[ok].mean()) if v.size else float("nan"))
        row += [x for p, x in zip(planners, pcts) if p != "current"]
        t.rows.append(row)
    return t


def benefit_table(agg: Aggregate, metrics: Sequence[str] = BENEFIT_METRICS) -> Table:
    """Benefit recovered per bin, for energy and high-velocity cells only (the metrics CFD is
    meant to improve); length and turbulent cells are changes against ``current`` in their
    own tables, never ratios."""
    surr = agg.surrogates()
    cols = ["speed", "angle"] + [f"{s} {m}" for s in surr for m in metrics]
    t = Table(
        "Benefit recovered, (M_current - M_surrogate) / (M_current - M_cfd), % (n/a: CFD "
        "no better than current, or its benefit within start-sampling noise or the "
        "current tie-break spread)",
        cols,
    )
    for si, ai, m in agg.cells():
        row = [agg.bins.speed_label(si), agg.bins.angle_label(ai)]
        for s in surr:
            for met in metrics:
                b = bin_benefit(agg, s, met, m)
                row.append(100 * b.value if b.defined else float("nan"))
        t.rows.append(row)
    return t


def headline_table(agg: Aggregate) -> Table:
    """cfd vs current per angle bin over all speeds: the four-way headline."""
    planners = [p for p in agg.planners if p != "current"]
    cols = ["angle"] + [
        f"{p} {lab}" for p in planners for lab in ("energy %", "high-velocity %", "length %", "turbulent %")
    ]
    t = Table(
        "Change against current per angle bin, all speed bins, collision-free trajectories on the same starts (%)", cols
    )
    for ai in range(agg.bins.shape[1]):
        m = agg.bin_mask(None, ai)
        if not m.any():
            continue
        row = [agg.bins.angle_label(ai)]
        for p in planners:
            ok = agg.valid(p, m)
            for met in ("energy_j", "high_velocity_cells", "length_m", "turbulent_cells"):
                v = agg.values(p, met, m)[ok]
                row.append(pct(v.mean(), agg.values("current", met, m)[ok].mean()) if v.size else float("nan"))
        t.rows.append(row)
    return t


def split_benefit_table(aggs: dict[str, Aggregate]) -> Table:
    """The headline side by side: per angle bin, CFD's energy saving and each surrogate's
    energy and high-velocity benefit recovered on each group of conditions (``aggs``: label ->
    Aggregate, e.g. held-out and training), so over-fitting shows at a glance."""
    labels = list(aggs)
    first = next(iter(aggs.values()))
    surr = first.surrogates()
    cols = ["angle"]
    for lab in labels:
        cols += [f"{lab}: conditions", f"{lab}: cfd energy saving %"]
        cols += [f"{lab}: {s} {k}" for s in surr for k in ("energy benefit %", "high-velocity benefit %")]
    t = Table(
        "Benefit recovered per angle bin, all speeds: "
        + " vs ".join(labels)
        + " conditions (%; n/a: undefined, see the noise rule)",
        cols,
    )
    # the last row pools every angle bin: held-out ranges that fill other bins than the
    # in-distribution conditions (an extrapolation study) still compare on one number
    for ai in [*range(first.bins.shape[1]), None]:
        row = [first.bins.angle_label(ai) if ai is not None else "all angles"]
        for lab in labels:
            agg = aggs[lab]
            m = agg.bin_mask(None, ai) if len(agg.conditions) else np.zeros(0, bool)
            if not m.any():
                row += [0, float("nan")] + [float("nan")] * (2 * len(surr))
                continue
            row += [int(m.sum()), -cfd_change(agg, "energy_j", m)]
            for s in surr:
                for met in BENEFIT_METRICS:
                    b = bin_benefit(agg, s, met, m) if s in agg.planners else Benefit(float("nan"), False)
                    row.append(100 * b.value if b.defined else float("nan"))
        t.rows.append(row)
    return t


def tie_break_table(agg: Aggregate) -> Table | None:
    """``current``'s true energy under random tie-breaks per bin: the noise floor of benefit."""
    t = Table(
        "Tie-break spread of current: true energy (J) of the geometric tie-break and of "
        "random ones (min / mean / max of the bin mean), and the CFD benefit beside it",
        [
            "speed",
            "angle",
            "tie-breaks",
            "geometric",
            "random min",
            "random mean",
            "random max",
            "spread % of current",
            "cfd benefit %",
        ],
    )
    for si, ai, m in agg.cells():
        tb = tie_break_means(agg, "energy_j", m)
        if tb.size == 0:
            return None
        cur = agg.values("current", "energy_j", m).mean()
        t.rows.append(
            [
                agg.bins.speed_label(si),
                agg.bins.angle_label(ai),
                int(tb.size),
                float(cur),
                float(tb.min()),
                float(tb.mean()),
                float(tb.max()),
                100 * float(np.ptp(tb)) / cur,
                -cfd_change(agg, "energy_j", m),
            ]
        )
    return t


def optimality_gap_table(agg: Aggregate) -> Table | None:
    if PAPER_ASTAR not in agg.planners:
        return None
    t = Table(
        "Paper mean-drag A* against the exact planner on the cfd field (planned cost)",
        ["speed", "angle", "suboptimal / trajectories", "mean gap %", "max gap %"],
    )
    for si, ai, m in agg.cells():
        conds = [c for c, k in zip(agg.conditions, m) if k]
        ex = np.array([agg.by["cfd"][c].planned_cost_j for c in conds]).ravel()
        pa = np.array([agg.by[PAPER_ASTAR][c].planned_cost_j for c in conds]).ravel()
        gap = 100 * (pa / ex - 1)
        t.rows.append(
            [
                agg.bins.speed_label(si),
                agg.bins.angle_label(ai),
                f"{int((gap > 1e-7).sum())} / {len(gap)}",
                float(gap.mean()),
                float(gap.max()),
            ]
        )
    return t


def collision_table(agg: Aggregate) -> Table | None:
    """Collision rate per bin of the rows that can collide (rasterised waypoint trajectories
    entering a hull voxel or leaving the domain): reported, never averaged as valid."""
    names = [p for p in agg.planners if agg.can_collide(p)]
    if not names:
        return None
    t = Table(
        "Collisions (trajectory enters a hull voxel or leaves the domain), path approximators",
        ["speed", "angle"]
        + [f"{n} colliding / trajectories" for n in names]
        + [f"{n} collision rate %" for n in names],
    )
    for si, ai, m in agg.cells():
        bad = {n: ~agg.valid(n, m) for n in names}
        t.rows.append(
            [agg.bins.speed_label(si), agg.bins.angle_label(ai)]
            + [f"{int(bad[n].sum())} / {bad[n].size}" for n in names]
            + [100 * float(bad[n].mean()) for n in names]
        )
    return t
