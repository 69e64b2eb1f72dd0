"""Reconstruction against planning utility: per-checkpoint scores and their rank correlations."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.benefit import bin_benefit
from evaluation.report.bootstrap import interval_text, percentile_interval
from evaluation.report.table import Table
from evaluation.score.reconstruction import frechet_distance
from evaluation.score.records import Record

RECON_KEYS = ("mse", "psnr", "ssim", "fd", "lpips", "wake_mse", "wake_psnr", "wake_ssim", "fd_wake", "lpips_wake")


def reconstruction_summary(records: Sequence[Record], planner: str) -> dict[str, float]:
    """Mean field scores over the held-out conditions a planner was scored on, FD and LPIPS."""
    recs = [r for r in records if r.planner == planner and r.recon]
    out = {k: float("nan") for k in RECON_KEYS}
    out["n_conditions"] = len(recs)
    out["lpips_reason"] = ""
    if not recs:
        return out
    for k in ("mse", "psnr", "ssim", "wake_mse", "wake_psnr", "wake_ssim"):
        out[k] = float(np.mean([r.recon[k] for r in recs]))
    if all(r.fid_features for r in recs):
        for suffix, key in (("", "fd"), ("_wake", "fd_wake")):
            real = np.array([r.fid_features["real" + suffix] for r in recs])
            fake = np.array([r.fid_features["fake" + suffix] for r in recs])
            out[key] = frechet_distance(real, fake)
    if all(r.lpips for r in recs):
        out["lpips"] = float(np.mean([r.lpips["all"] for r in recs]))
        out["lpips_wake"] = float(np.mean([r.lpips["wake"] for r in recs]))
    else:
        out["lpips_reason"] = recs[0].lpips_reason or ""
    return out


def utility_summary(agg: Aggregate, planner: str) -> dict[str, float]:
    m = agg.bin_mask(None, None)
    out = {}
    for key, met in (("energy_benefit", "energy_j"), ("high_velocity_benefit", "high_velocity_cells")):
        b = bin_benefit(agg, planner, met, m)
        out[key] = 100 * b.value if b.defined else float("nan")
    return out


UTILITY_METRICS = {"energy_benefit": "energy_j", "high_velocity_benefit": "high_velocity_cells"}


def sweep_data(
    records: Sequence[Record], names: Sequence[str], runs: dict[str, str] | None = None
) -> "SweepData | None":
    """Per-condition arrays of the held-out conditions every checkpoint was reconstructed and
    planned on; None when there is none."""
    from evaluation.report.correlation import SweepData

    by = {(r.planner, r.index): r for r in records}
    conds = sorted({r.index for r in records if r.recon})
    conds = [
        i
        for i in conds
        if ("current", i) in by and ("cfd", i) in by and all((n, i) in by and by[(n, i)].recon for n in names)
    ]
    if not conds or not names:
        return None
    recon = {
        k: np.array([[by[(n, i)].recon[k] for i in conds] for n in names], float)
        for k in ("mse", "psnr", "ssim", "wake_mse", "wake_psnr", "wake_ssim")
    }
    if all(by[(n, i)].lpips for n in names for i in conds):
        recon["lpips"] = np.array([[by[(n, i)].lpips["all"] for i in conds] for n in names])
        recon["lpips_wake"] = np.array([[by[(n, i)].lpips["wake"] for i in conds] for n in names])
    features = {}
    if all(by[(n, i)].fid_features for n in names for i in conds):
        for key, suffix in (("fd", ""), ("fd_wake", "_wake")):
            features[key] = tuple(
                np.array([[by[(n, i)].fid_features[side + suffix] for i in conds] for n in names])
                for side in ("real", "fake")
            )
    gain, cfd_gain = {}, {}
    for u, met in UTILITY_METRICS.items():
        cur = np.array([by[("current", i)].per_start(met) for i in conds], float)  # (C, K)
        cfd = np.array([by[("cfd", i)].per_start(met) for i in conds], float)
        cfd_gain[u] = np.repeat((cur - cfd).sum(1)[None], len(names), 0)
        gain[u] = np.array([(cur - np.array([by[(n, i)].per_start(met) for i in conds], float)).sum(1) for n in names])
    e_cfd = np.array([np.mean(by[("cfd", i)].energy_j) for i in conds])
    regret = np.array([[100 * (np.mean(by[(n, i)].energy_j) / e - 1) for i, e in zip(conds, e_cfd)] for n in names])
    return SweepData(list(names), recon, features, gain, cfd_gain, regret, [str((runs or {}).get(n, n)) for n in names])


def metric_difference_table(data, metrics: Sequence[str], draws: np.ndarray, n_boot: int) -> Table | None:
    """|rho| of the strongest metric minus |rho| of each other, energy benefit, with intervals
    from the same nested draws (runs, checkpoints within runs, conditions)."""
    from evaluation.report.correlation import rank_correlation

    point = {
        k: rank_correlation(data.metric_values(k), data.utility_values("energy_benefit"))
        for k in metrics
        if k not in data.features
    }
    point = {k: v for k, v in point.items() if np.isfinite(v)}
    if len(point) < 2:
        return None
    best = max(point, key=lambda k: abs(point[k]))
    bi = list(metrics).index(best)
    t = Table(
        f"Which reconstruction metric tracks energy benefit best? abs(Spearman) of {best} "
        "minus abs(Spearman) of each other metric, across checkpoints, 95 % interval "
        f"over {n_boot} nested resamples (runs, checkpoints within runs, conditions; the "
        "same draws for both metrics)",
        ["metric A", "metric B", "abs(rho A) - abs(rho B)", "95 % interval", "A beyond noise"],
    )
    for k, v in point.items():
        if k == best:
            continue
        lo, hi = percentile_interval(np.abs(draws[bi]) - np.abs(draws[list(metrics).index(k)]))
        t.rows.append(
            [best, k, abs(point[best]) - abs(v), interval_text(lo, hi), "yes" if np.isfinite(lo) and lo > 0 else "no"]
        )
    return t


def correlation_tables(
    data, n_boot: int = 1000, seed: int = 0, label: str = "held-out"
) -> tuple[Table, Table, list, Table | None]:
    """(across-checkpoint table, per-condition table, correlations, metric-difference table) of a
    sweep; ``label`` names the conditions scored (``held-out``, ``val``)."""
    from evaluation.report.correlation import across_checkpoints, run_resampled, within_checkpoints

    metrics = [k for k in RECON_KEYS if k in data.recon or k in data.features]
    corr = Table(
        f"Rank correlation across checkpoints between reconstruction ({label} conditions) "
        f"and benefit recovered, with bootstrap 95 % intervals over conditions ({n_boot} "
        f"resamples; {min(n_boot, 200)} for the Frechet distance); n/a below 3 checkpoints",
        [
            "reconstruction metric",
            "utility",
            "Spearman",
            "Spearman 95 % interval",
            "Spearman 95 % interval, runs resampled",
            "Kendall",
            "Kendall 95 % interval",
            "checkpoints",
            "runs",
            "conditions",
        ],
    )
    found = []
    n_runs = len(set(data.runs or data.names))
    nested = {u: run_resampled(data, metrics, u, "spearman", n_boot, seed) for u in UTILITY_METRICS}
    for i, k in enumerate(metrics):
        for u in UTILITY_METRICS:
            sp = across_checkpoints(data, k, u, "spearman", n_boot, seed)
            kd = across_checkpoints(data, k, u, "kendall", n_boot, seed)
            found += [sp, kd]
            lo, hi = percentile_interval(nested[u][i])
            corr.rows.append(
                [
                    k,
                    u,
                    sp.value,
                    interval_text(sp.low, sp.high),
                    interval_text(lo, hi),
                    kd.value,
                    interval_text(kd.low, kd.high),
                    sp.n_checkpoints,
                    n_runs,
                    sp.n_conditions,
                ]
            )
    differences = metric_difference_table(data, metrics, nested["energy_benefit"], n_boot)
    per = Table(
        "Per-condition view: Spearman across conditions, within each checkpoint, between "
        "the condition's reconstruction metric and its energy regret against cfd (% "
        "above the optimum); median and range over checkpoints",
        ["reconstruction metric", "median", "min", "max", "checkpoints", "conditions"],
    )
    for k in metrics:
        if k in data.features:
            continue
        r = within_checkpoints(data, k)
        ok = r[np.isfinite(r)]
        per.rows.append(
            [
                k,
                float(np.median(ok)) if ok.size else float("nan"),
                float(ok.min()) if ok.size else float("nan"),
                float(ok.max()) if ok.size else float("nan"),
                int(ok.size),
                data.n_conditions,
            ]
        )
    return corr, per, found, differences


def utility_table(
    records: Sequence[dict],
    agg: Aggregate,
    names: Sequence[str] | None = None,
    n_boot: int = 1000,
    runs: dict[str, str] | None = None,
    label: str = "held-out",
    recon_label: str | None = None,
) -> tuple[Table, Table, list[dict], Table | None, list]:
    """(checkpoint table, correlation table, per-checkpoint dicts, per-condition table,
    correlations) for field surrogates ``names``, planned on the ``label`` conditions and their
    fields scored on the ``recon_label`` ones (default: the same)."""
    summaries = []
    for s in names if names is not None else agg.surrogates():
        row = {"checkpoint": s, **reconstruction_summary(records, s), **utility_summary(agg, s)}
        summaries.append(row)
    cols = [
        "checkpoint",
        "MSE",
        "PSNR (dB)",
        "SSIM",
        "FD",
        "LPIPS",
        "wake MSE",
        "energy benefit %",
        "high-velocity benefit %",
    ]
    t = Table(
        f"Reconstruction ({recon_label or label} conditions, v / U) against planning "
        f"utility (benefit recovered, all {label} bins)",
        cols,
    )
    for r in summaries:
        t.rows.append(
            [
                r["checkpoint"],
                r["mse"],
                r["psnr"],
                r["ssim"],
                r["fd"],
                r["lpips"],
                r["wake_mse"],
                r["energy_benefit"],
                r["high_velocity_benefit"],
            ]
        )
    data = sweep_data(records, [r["checkpoint"] for r in summaries], runs)
    if data is None:
        corr = Table(
            f"Rank correlation across checkpoints: no {label} condition with reconstruction scores",
            ["reconstruction metric", "utility", "Spearman"],
        )
        return t, corr, summaries, None, [], None
    corr, per, found, diff = correlation_tables(data, n_boot, label=label)
    return t, corr, summaries, per, found, diff
