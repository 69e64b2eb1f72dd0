"""Evaluation figures (PNG): metric maps over speed x angle (paper Figures 3-5), example
trajectories over field slices, reconstruction-vs-utility scatter."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.bootstrap import interval_text


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def condition_grid(agg: Aggregate, planner: str, metric: str):
    """Mean over starts per condition on the (speed, angle) lattice: (speeds, angles, Z)."""
    speeds = np.unique(agg.speed)
    angles = np.unique(agg.angle)
    Z = np.full((len(speeds), len(angles)), np.nan)
    vals = agg.values(planner, metric).mean(axis=1)
    for v, s, a in zip(vals, agg.speed, agg.angle):
        Z[np.searchsorted(speeds, s), np.searchsorted(angles, a)] = v
    return speeds, angles, Z


def metric_maps(agg: Aggregate, metric: str, label: str, out: Path) -> Path:
    """Rows: value, difference and % against current; columns: planners."""
    plt = _plt()
    planners = agg.planners
    # constrained layout solves for every axis and colorbar together: 8 s of a 21-column sweep
    # figure on a CPU of this project's CI class; wide figures take fixed margins instead
    wide = len(planners) > 8
    fig, axes = plt.subplots(
        3, len(planners), figsize=(3.2 * len(planners), 8.4), constrained_layout=not wide, squeeze=False
    )
    if wide:
        fig.subplots_adjust(left=0.02, right=0.99, bottom=0.06, top=0.96, wspace=0.55, hspace=0.4)
    _, _, base = condition_grid(agg, "current", metric)
    for c, p in enumerate(planners):
        s, a, Z = condition_grid(agg, p, metric)
        ext = [a.min() - 2.5, a.max() + 2.5, s.min(), s.max()]
        for r, (img, name, cmap) in enumerate(
            (
                (Z, label, "viridis"),
                (Z - base, "minus current", "RdBu_r"),
                (100 * (Z - base) / base, "% vs current", "RdBu_r"),
            )
        ):
            ax = axes[r, c]
            if r == 0:
                im = ax.imshow(img, origin="lower", aspect="auto", extent=ext, cmap=cmap)
            else:
                m = np.nanmax(np.abs(img)) or 1.0
                im = ax.imshow(img, origin="lower", aspect="auto", extent=ext, cmap=cmap, vmin=-m, vmax=m)
            ax.set_title(f"{p}: {name}", fontsize=9)
            ax.set_xlabel("angle (deg)")
            ax.set_ylabel("speed (m/s)")
            fig.colorbar(im, ax=ax, shrink=0.8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def trajectory_figure(
    truth: np.ndarray, solid: np.ndarray, paths: dict[str, list[np.ndarray]], title: str, out: Path
) -> Path:
    """Paths of every planner over the horizontal (x, y) and vertical (x, z) axis planes."""
    from surrogates.data.slices import axis_slices

    plt = _plt()
    h, v = axis_slices(np.where(solid, np.nan, truth))
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, img, (a, b), name in (
        (axes[0], h, (0, 1), "horizontal plane z = 0 (x, y)"),
        (axes[1], v, (0, 2), "vertical plane y = 0 (x, z)"),
    ):
        im = ax.imshow(img.T, origin="lower", cmap="Greys_r")
        for n, (planner, ps) in enumerate(paths.items()):
            for k, p in enumerate(ps):
                ax.plot(
                    p[:, a], p[:, b], color=colors[n % len(colors)], lw=1, alpha=0.8, label=planner if k == 0 else None
                )
        ax.set_title(name)
        fig.colorbar(im, ax=ax, shrink=0.7, label="v (m/s)")
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def utility_scatter(summaries: list[dict], out: Path, label: str = "held-out") -> Path:
    """Energy benefit against four reconstruction scores, one point per checkpoint, both on the
    ``label`` conditions."""
    plt = _plt()
    keys = [("psnr", "PSNR (dB)"), ("ssim", "SSIM"), ("wake_mse", "wake-region MSE"), ("fd", "Frechet distance")]
    fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.6), constrained_layout=True)
    for ax, (k, lab) in zip(axes, keys):
        for r in summaries:
            ax.scatter(r[k], r["energy_benefit"], s=40)
            ax.annotate(r["checkpoint"], (r[k], r["energy_benefit"]), fontsize=8)
        ax.set_xlabel(f"{lab} ({label} conditions)")
        ax.set_ylabel(f"energy benefit recovered, {label} (%)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def correlation_scatters(
    summaries: list[dict], correlations: list, folder: Path, label: str = "held-out"
) -> list[Path]:
    """One scatter per (reconstruction metric, utility) pair across checkpoints, the Spearman
    correlation and its bootstrap interval in the title."""
    plt = _plt()
    folder.mkdir(parents=True, exist_ok=True)
    outs = []
    for c in correlations:
        x = [r.get(c.metric, float("nan")) for r in summaries]
        y = [r.get(c.utility, float("nan")) for r in summaries]
        if not any(np.isfinite(v) for v in x):
            continue
        fig, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
        ax.scatter(x, y, s=30)
        if len(summaries) <= 8:  # a sweep's names would cover the points; its table has them
            for r, xi, yi in zip(summaries, x, y):
                ax.annotate(r["checkpoint"], (xi, yi), fontsize=6)
        ax.set_xlabel(f"{c.metric} ({label} conditions)")
        ax.set_ylabel(f"{c.utility.replace('_', ' ')} recovered (%)")
        iv = interval_text(c.low, c.high)
        ax.set_title(
            f"Spearman {c.value:+.2f}, 95 % interval {iv}\n{c.n_checkpoints} checkpoints, {c.n_conditions} conditions",
            fontsize=9,
        )
        out = folder / f"{c.metric}_vs_{c.utility}.png"
        fig.savefig(out, dpi=80)
        plt.close(fig)
        outs.append(out)
    return outs
