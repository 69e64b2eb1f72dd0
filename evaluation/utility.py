"""Reconstruction against planning utility: per-checkpoint scores and their rank correlations."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.stats import spearmanr

from .reconstruction import frechet_distance
from .tables import Aggregate, Table, bin_benefit, surrogate_names

RECON_KEYS = ("mse", "psnr", "ssim", "fd", "lpips", "wake_mse", "wake_psnr", "wake_ssim", "fd_wake", "lpips_wake")
UTILITY_KEYS = ("energy_benefit", "high_velocity_benefit")


def reconstruction_summary(records: Sequence[dict], planner: str) -> dict[str, float]:
    """Mean field scores over the held-out conditions a planner was scored on, FD and LPIPS."""
    recs = [r for r in records if r["planner"] == planner and r.get("recon")]
    out = {k: float("nan") for k in RECON_KEYS}
    out["n_conditions"] = len(recs)
    out["lpips_reason"] = ""
    if not recs:
        return out
    for k in ("mse", "psnr", "ssim", "wake_mse", "wake_psnr", "wake_ssim"):
        out[k] = float(np.mean([r["recon"][k] for r in recs]))
    if all(r.get("fid_features") for r in recs):
        for suffix, key in (("", "fd"), ("_wake", "fd_wake")):
            real = np.array([r["fid_features"]["real" + suffix] for r in recs])
            fake = np.array([r["fid_features"]["fake" + suffix] for r in recs])
            out[key] = frechet_distance(real, fake)
    if all(r.get("lpips") for r in recs):
        out["lpips"] = float(np.mean([r["lpips"]["all"] for r in recs]))
        out["lpips_wake"] = float(np.mean([r["lpips"]["wake"] for r in recs]))
    else:
        out["lpips_reason"] = recs[0].get("lpips_reason") or ""
    return out


def utility_summary(agg: Aggregate, planner: str) -> dict[str, float]:
    m = agg.bin_mask(None, None)
    out = {}
    for key, met in (("energy_benefit", "energy_j"), ("high_velocity_benefit", "high_velocity_cells")):
        b = bin_benefit(agg, planner, met, m)
        out[key] = 100 * b.value if b.defined else float("nan")
    return out


def utility_table(records: Sequence[dict], agg: Aggregate, names: Sequence[str] | None = None) -> tuple[Table, Table, list[dict]]:
    """(checkpoint table, Spearman table, per-checkpoint dicts) for field surrogates ``names``."""
    summaries = []
    for s in names if names is not None else surrogate_names(agg):
        row = {"checkpoint": s, **reconstruction_summary(records, s), **utility_summary(agg, s)}
        summaries.append(row)
    cols = ["checkpoint", "MSE", "PSNR (dB)", "SSIM", "FD", "LPIPS", "wake MSE", "energy benefit %", "high-velocity benefit %"]
    t = Table("Reconstruction (held-out conditions, v / U) against planning utility (benefit recovered, all bins)", cols)
    for r in summaries:
        t.rows.append([r["checkpoint"], r["mse"], r["psnr"], r["ssim"], r["fd"], r["lpips"], r["wake_mse"], r["energy_benefit"], r["high_velocity_benefit"]])
    corr = Table("Spearman rank correlation across checkpoints (n/a below 3 checkpoints or constant columns)", ["reconstruction metric"] + list(UTILITY_KEYS))
    for k in ("mse", "psnr", "ssim", "fd", "lpips", "wake_mse"):
        row = [k]
        for u in UTILITY_KEYS:
            x = np.array([r[k] for r in summaries], float)
            y = np.array([r[u] for r in summaries], float)
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                row.append(float(spearmanr(x[ok], y[ok]).statistic))
            else:
                row.append(float("nan"))
        corr.rows.append(row)
    return t, corr, summaries
