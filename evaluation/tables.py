"""Aggregate cached records into the paper's tables (Tables 5-10) and write CSV, Markdown, LaTeX."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from surrogates.atomic import atomic_write_text

from .bins import Bins

METRICS = ("energy_j", "length_m", "high_velocity_cells", "turbulent_cells")
METRIC_LABELS = {
    "energy_j": "Energy (J)",
    "length_m": "Length (m)",
    "high_velocity_cells": "High-velocity cells",
    "turbulent_cells": "Turbulent cells",
    "search_seconds": "Search time (s, all starts)",
}


@dataclass
class Table:
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)

    def _fmt(self, v) -> str:
        if isinstance(v, float):
            if math.isnan(v):
                return "n/a"
            return f"{v:.4g}"
        return str(v)

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([self._fmt(v) for v in r])
        return buf.getvalue()

    def to_markdown(self) -> str:
        lines = [f"**{self.title}**", "", "| " + " | ".join(self.columns) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(self._fmt(v) for v in r) + " |" for r in self.rows]
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
        esc = lambda s: str(s).replace("%", r"\%").replace("_", r"\_").replace("±", r"$\pm$")  # noqa: E731
        head = " & ".join(esc(c) for c in self.columns) + r" \\"
        body = "\n".join(" & ".join(esc(self._fmt(v)) for v in r) + r" \\" for r in self.rows)
        return (
            "\\begin{table}[!ht]\n\\centering\\small\n\\begin{tabular}{" + "l" * len(self.columns) + "}\n\\toprule\n"
            + head + "\n\\midrule\n" + body + "\n\\bottomrule\n\\end{tabular}\n\\caption{" + esc(self.title) + "}\n\\end{table}\n"
        )

    def write(self, folder: Path, stem: str) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        for ext, text in (("csv", self.to_csv()), ("md", self.to_markdown()), ("tex", self.to_latex())):
            atomic_write_text(folder / f"{stem}.{ext}", text)


def trajectory_rows(records: Sequence[dict]) -> list[dict]:
    """One row per (condition, planner, start), with the condition's split for that planner
    (``train``, ``val``, ``test`` or ``unseen``) and whether the trajectory collided."""
    rows = []
    for r in records:
        n = len(r["starts"])
        coll = r.get("collision") or [False] * n
        for k in range(n):
            rows.append(
                {
                    "condition": r["index"],
                    "speed": r["speed"],
                    "angle": r["angle"],
                    "split": r.get("split", ""),
                    "planner": r["planner"],
                    "start": k,
                    "start_i": r["starts"][k][0],
                    "start_j": r["starts"][k][1],
                    "start_k": r["starts"][k][2],
                    **{m: r[m][k] for m in METRICS},
                    "collision": bool(coll[k]),
                    "planned_cost_j": r["planned_cost_j"][k],
                    "search_seconds_condition": r["search_seconds"],
                    "field_seconds": r["field_seconds"],
                }
            )
    return rows


def write_rows_csv(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


class Aggregate:
    """Records indexed by planner, with per-trajectory arrays aligned across planners."""

    def __init__(self, records: Sequence[dict], bins: Bins = Bins()):
        self.bins = bins
        by = {}
        for r in records:
            by.setdefault(r["planner"], {})[r["index"]] = r
        self.planners = list(by)
        self.by = by
        ref = by["current"]
        self.conditions = sorted(ref)
        self.speed = np.array([ref[i]["speed"] for i in self.conditions])
        self.angle = np.array([ref[i]["angle"] for i in self.conditions])
        self.sbin = bins.speed_bin(self.speed)
        self.abin = bins.angle_bin(self.angle)

    def values(self, planner: str, metric: str, mask: np.ndarray | None = None) -> np.ndarray:
        """(n_conditions_in_mask, n_starts) per-trajectory values, or (n,) for search_seconds."""
        conds = [c for c, m in zip(self.conditions, mask if mask is not None else np.ones(len(self.conditions), bool)) if m]
        if metric == "search_seconds":
            return np.array([self.by[planner][c]["search_seconds"] for c in conds], float)
        return np.array([self.by[planner][c][metric] for c in conds], float)

    def valid(self, planner: str, mask: np.ndarray | None = None) -> np.ndarray:
        """(n_conditions_in_mask, n_starts) bool: collision-free trajectories of ``planner``."""
        conds = [c for c, m in zip(self.conditions, mask if mask is not None else np.ones(len(self.conditions), bool)) if m]
        return np.array([~np.asarray(self.by[planner][c].get("collision") or [False] * len(self.by[planner][c]["starts"]), bool) for c in conds]).reshape(len(conds), -1)

    def can_collide(self, planner: str) -> bool:
        """Trajectory rows (path approximators) can collide; the planners' paths cannot."""
        return any(r.get("queue") == "none" for r in self.by[planner].values())

    def bin_mask(self, si: int | None, ai: int | None) -> np.ndarray:
        m = (self.sbin >= 0) & (self.abin >= 0)
        if si is not None:
            m &= self.sbin == si
        if ai is not None:
            m &= self.abin == ai
        return m

    def cells(self):
        S, A = self.bins.shape
        for si in range(S):
            for ai in range(A):
                m = self.bin_mask(si, ai)
                if m.any():
                    yield si, ai, m


def pct(a: float, b: float) -> float:
    return 100.0 * (a - b) / b if b else float("nan")


def metric_table(agg: Aggregate, metric: str) -> Table:
    """Per bin and planner: mean ± std over collision-free trajectories (with their count when a
    row can collide) and the % change against ``current`` on the same starts."""
    planners = agg.planners
    cols = ["speed", "angle", "conditions"] + [f"{p} mean ± std" for p in planners] + [f"{p} % vs current" for p in planners if p != "current"]
    t = Table(f"{METRIC_LABELS[metric]} per bin (ground-truth field; colliding trajectories left out, count shown)", cols)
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


def surrogate_names(agg: Aggregate) -> list[str]:
    from .benchmark import BUILTIN, PAPER_ASTAR

    return [p for p in agg.planners if p not in BUILTIN and p != PAPER_ASTAR]


def benefit_table(agg: Aggregate, metrics: Sequence[str] = BENEFIT_METRICS) -> Table:
    """Benefit recovered per bin, for energy and high-velocity cells only (the metrics CFD is
    meant to improve); length and turbulent cells are changes against ``current`` in their
    own tables, never ratios."""
    surr = surrogate_names(agg)
    cols = ["speed", "angle"] + [f"{s} {m}" for s in surr for m in metrics]
    t = Table("Benefit recovered, (M_current - M_surrogate) / (M_current - M_cfd), % (n/a: CFD no better than current, or its benefit within start-sampling noise or the current tie-break spread)", cols)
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
    cols = ["angle"] + [f"{p} {lab}" for p in planners for lab in ("energy %", "high-velocity %", "length %", "turbulent %")]
    t = Table("Change against current per angle bin, all speed bins, collision-free trajectories on the same starts (%)", cols)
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
    surr = surrogate_names(first)
    cols = ["angle"]
    for lab in labels:
        cols += [f"{lab}: conditions", f"{lab}: cfd energy saving %"]
        cols += [f"{lab}: {s} {k}" for s in surr for k in ("energy benefit %", "high-velocity benefit %")]
    t = Table("Benefit recovered per angle bin, all speeds: " + " vs ".join(labels) + " conditions (%; n/a: undefined, see the noise rule)", cols)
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
            row += [int(m.sum()), -pct(agg.values("cfd", "energy_j", m).mean(), agg.values("current", "energy_j", m).mean())]
            for s in surr:
                for met in BENEFIT_METRICS:
                    b = bin_benefit(agg, s, met, m) if s in agg.planners else Benefit(float("nan"), False)
                    row.append(100 * b.value if b.defined else float("nan"))
        t.rows.append(row)
    return t


def tie_break_table(agg: Aggregate) -> Table | None:
    """``current``'s true energy under random tie-breaks per bin: the noise floor of benefit."""
    t = Table("Tie-break spread of current: true energy (J) of the geometric tie-break and of random ones (min / mean / max of the bin mean), and the CFD benefit beside it", ["speed", "angle", "tie-breaks", "geometric", "random min", "random mean", "random max", "spread % of current", "cfd benefit %"])
    for si, ai, m in agg.cells():
        tb = tie_break_means(agg, "energy_j", m)
        if tb.size == 0:
            return None
        cur = agg.values("current", "energy_j", m).mean()
        cfd = agg.values("cfd", "energy_j", m).mean()
        t.rows.append([agg.bins.speed_label(si), agg.bins.angle_label(ai), int(tb.size), float(cur), float(tb.min()), float(tb.mean()), float(tb.max()), 100 * float(np.ptp(tb)) / cur, -pct(cfd, cur)])
    return t


def optimality_gap_table(agg: Aggregate) -> Table | None:
    from .benchmark import PAPER_ASTAR

    if PAPER_ASTAR not in agg.planners:
        return None
    t = Table("Paper mean-drag A* against the exact planner on the cfd field (planned cost)", ["speed", "angle", "suboptimal / trajectories", "mean gap %", "max gap %"])
    for si, ai, m in agg.cells():
        conds = [c for c, k in zip(agg.conditions, m) if k]
        ex = np.array([agg.by["cfd"][c]["planned_cost_j"] for c in conds]).ravel()
        pa = np.array([agg.by[PAPER_ASTAR][c]["planned_cost_j"] for c in conds]).ravel()
        gap = 100 * (pa / ex - 1)
        t.rows.append([agg.bins.speed_label(si), agg.bins.angle_label(ai), f"{int((gap > 1e-7).sum())} / {len(gap)}", float(gap.mean()), float(gap.max())])
    return t


def collision_table(agg: Aggregate) -> Table | None:
    """Collision rate per bin of the rows that can collide (rasterised waypoint trajectories
    entering a hull voxel or leaving the domain): reported, never averaged as valid."""
    names = [p for p in agg.planners if agg.can_collide(p)]
    if not names:
        return None
    t = Table("Collisions (trajectory enters a hull voxel or leaves the domain), path approximators", ["speed", "angle"] + [f"{n} colliding / trajectories" for n in names] + [f"{n} collision rate %" for n in names])
    for si, ai, m in agg.cells():
        bad = {n: ~agg.valid(n, m) for n in names}
        t.rows.append([agg.bins.speed_label(si), agg.bins.angle_label(ai)] + [f"{int(bad[n].sum())} / {bad[n].size}" for n in names] + [100 * float(bad[n].mean()) for n in names])
    return t
