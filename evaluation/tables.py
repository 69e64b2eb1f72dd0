"""Aggregate cached records into the paper's tables (Tables 5-10) and write CSV, Markdown, LaTeX."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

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
            tmp = folder / f".{stem}.{ext}.tmp"
            tmp.write_text(text)
            tmp.replace(folder / f"{stem}.{ext}")


def trajectory_rows(records: Sequence[dict]) -> list[dict]:
    """One row per (condition, planner, start)."""
    rows = []
    for r in records:
        n = len(r["starts"])
        for k in range(n):
            rows.append(
                {
                    "condition": r["index"],
                    "speed": r["speed"],
                    "angle": r["angle"],
                    "planner": r["planner"],
                    "start": k,
                    "start_i": r["starts"][k][0],
                    "start_j": r["starts"][k][1],
                    "start_k": r["starts"][k][2],
                    **{m: r[m][k] for m in METRICS},
                    "planned_cost_j": r["planned_cost_j"][k],
                    "search_seconds_condition": r["search_seconds"],
                    "field_seconds": r["field_seconds"],
                }
            )
    return rows


def write_rows_csv(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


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
    planners = agg.planners
    cols = ["speed", "angle", "n"] + [f"{p} mean ± std" for p in planners] + [f"{p} % vs current" for p in planners if p != "current"]
    t = Table(f"{METRIC_LABELS[metric]} per bin (ground-truth field)", cols)
    for si, ai, m in agg.cells():
        vals = {p: agg.values(p, metric, m).ravel() for p in planners}
        row = [agg.bins.speed_label(si), agg.bins.angle_label(ai), int(m.sum())]
        row += [f"{vals[p].mean():.4g} ± {vals[p].std():.3g}" for p in planners]
        row += [pct(vals[p].mean(), vals["current"].mean()) for p in planners if p != "current"]
        t.rows.append(row)
    return t


@dataclass(frozen=True)
class Benefit:
    value: float  # fraction; nan when undefined
    defined: bool
    reason: str = ""


def benefit_recovered(current: np.ndarray, cfd: np.ndarray, surrogate: np.ndarray, noise_sigmas: float = 2.0) -> Benefit:
    """(M_current - M_surrogate) / (M_current - M_cfd) over paired trajectories.

    Undefined when the CFD benefit is within noise of zero: |mean(d)| <= ``noise_sigmas`` standard
    errors of the paired differences d = M_current - M_cfd (or exactly zero).
    """
    d = (np.asarray(current, float) - np.asarray(cfd, float)).ravel()
    ds = (np.asarray(current, float) - np.asarray(surrogate, float)).ravel()
    denom = d.mean()
    se = d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else 0.0
    if denom == 0 or abs(denom) <= noise_sigmas * se:
        return Benefit(float("nan"), False, f"CFD benefit {denom:.3g} within {noise_sigmas} SE ({se:.3g}) of zero")
    return Benefit(float(ds.mean() / denom), True)


def surrogate_names(agg: Aggregate) -> list[str]:
    from .benchmark import BUILTIN, PAPER_ASTAR

    return [p for p in agg.planners if p not in BUILTIN and p != PAPER_ASTAR]


def benefit_table(agg: Aggregate, metrics: Sequence[str] = METRICS) -> Table:
    surr = surrogate_names(agg)
    cols = ["speed", "angle"] + [f"{s} {m}" for s in surr for m in metrics]
    t = Table("Benefit recovered, (M_current - M_surrogate) / (M_current - M_cfd), % (n/a: CFD benefit within noise)", cols)
    for si, ai, m in agg.cells():
        row = [agg.bins.speed_label(si), agg.bins.angle_label(ai)]
        for s in surr:
            for met in metrics:
                b = benefit_recovered(agg.values("current", met, m), agg.values("cfd", met, m), agg.values(s, met, m))
                row.append(100 * b.value if b.defined else float("nan"))
        t.rows.append(row)
    return t


def headline_table(agg: Aggregate) -> Table:
    """cfd vs current per angle bin over all speeds: the four-way headline."""
    planners = [p for p in agg.planners if p != "current"]
    cols = ["angle"] + [f"{p} {lab}" for p in planners for lab in ("energy %", "high-velocity %", "length %", "turbulent %")]
    t = Table("Change against current per angle bin, all speed bins (%)", cols)
    for ai in range(agg.bins.shape[1]):
        m = agg.bin_mask(None, ai)
        if not m.any():
            continue
        row = [agg.bins.angle_label(ai)]
        for p in planners:
            for met in ("energy_j", "high_velocity_cells", "length_m", "turbulent_cells"):
                row.append(pct(agg.values(p, met, m).mean(), agg.values("current", met, m).mean()))
        t.rows.append(row)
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


def solid_waypoints_table(agg: Aggregate) -> Table | None:
    """Path approximators' waypoints inside hull voxels, per bin: reported, never hidden."""
    names = [p for p in agg.planners if "solid_waypoints" in next(iter(agg.by[p].values()))]
    if not names:
        return None
    t = Table("Waypoints inside solid (hull) voxels, path approximators", ["speed", "angle"] + [f"{n} mean per trajectory" for n in names] + [f"{n} trajectories with any" for n in names])
    for si, ai, m in agg.cells():
        vals = {n: agg.values(n, "solid_waypoints", m).ravel() for n in names}
        t.rows.append([agg.bins.speed_label(si), agg.bins.angle_label(ai)] + [float(vals[n].mean()) for n in names] + [f"{int((vals[n] > 0).sum())} / {len(vals[n])}" for n in names])
    return t
