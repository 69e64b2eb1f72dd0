"""Timing table like the paper's Table 4, measured honestly: warm-up calls first, CUDA
synchronised around each timed call, median of N, the hardware named."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from evaluation.report.table import Table
from surrogates.hardware import hardware_name


def median_time(
    fn: Callable[[], object], repeats: int = 5, warmup: int = 2, sync: Callable[[], None] | None = None
) -> tuple[float, float]:
    """(median, min) seconds of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        if sync:
            sync()
        t = time.perf_counter()
        fn()
        if sync:
            sync()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), float(np.min(ts))


def timing_table(
    pipelines: dict,
    truth: np.ndarray,
    solid: np.ndarray,
    goal,
    starts,
    voxel_m: float,
    speed: float,
    angle: float,
    repeats: int = 5,
    device: str = "cpu",
) -> Table:
    """pipelines: {name: SurrogatePipeline}. Rows: slice model, each 3D generator, full pipeline,
    exact planner search (36 starts, cfd field), and the paper's A* per start."""
    import torch

    from planning import plan

    sync = (lambda: torch.cuda.synchronize()) if device.startswith("cuda") else None
    R = truth.shape[0]
    t = Table(
        f"Timing, median of {repeats} after warm-up, on {hardware_name(device)}; planning grid {R}^3",
        ["component", "path", "grid", "median (s)", "min (s)"],
    )
    for name, pipe in pipelines.items():
        s = torch.tensor([float(speed)], device=pipe.device)
        a = torch.tensor([float(angle)], device=pipe.device)
        with torch.no_grad():
            zs = torch.zeros(1, pipe.slice_net.latent_dim, device=pipe.device)
            med, mn = median_time(lambda: pipe.slice_net(s, a, zs), repeats, sync=sync)
            rs = int(pipe.slice_net.resolution)
            t.rows.append(["slice model", name, f"{rs}^2 planes", med, mn])
            planes = pipe.slice_net(s, a, zs)
            zv = torch.zeros(1, pipe.volume_net.latent_dim, device=pipe.device)
            med, mn = median_time(lambda: pipe.volume_net(planes[:, :1], planes[:, 1:], s, a, zv), repeats, sync=sync)
            g = pipe.resolution
            t.rows.append(["3D generator", name, f"{g}^3 (native)", med, mn])
        med, mn = median_time(lambda: pipe.predict(speed, angle, R), repeats, sync=sync)
        t.rows.append(
            ["full pipeline (field only)", name, f"{g}^3" + (f", resized to {R}^3" if g != R else ""), med, mn]
        )
    res = []
    med, mn = median_time(lambda: res.append(plan(truth, solid, goal, starts, voxel_m)), repeats)
    t.rows.append(
        [
            f"exact search with geometric tie-break, {len(starts)} starts ({res[-1].queue} queue)",
            "cfd field",
            f"{R}^3",
            med,
            mn,
        ]
    )
    pm = plan(truth, solid, goal, starts[:4], voxel_m, method="astar", heuristic="paper_mean")
    t.rows.append(
        [
            "paper mean-drag A*, per start",
            "cfd field",
            f"{R}^3",
            float(np.median(pm.per_start_seconds)),
            float(pm.per_start_seconds.min()),
        ]
    )
    return t


def report_timing(ds, sources, repeats: int, device: str, n_starts: int, seed: int) -> Table:
    """The report's timing table at the condition nearest 2.5 m/s, 20 deg: every checkpoint's
    pipeline and the search (:func:`timing_table`), and one trajectory of each path approximator."""
    from evaluation.report.examples import nearest_condition
    from evaluation.score.sources import TRAJECTORY
    from planning import condition_starts, voxel_to_metres

    i = nearest_condition(ds, 2.5, 20.0)
    speed, angle = float(ds.speed[i]), float(ds.angle[i])
    starts = condition_starts(ds.solid, speed, angle, n_starts, seed)
    pipes = {s.name: s.timing_pipeline() for s in sources if s.timing_pipeline() is not None}
    t = timing_table(pipes, ds.velocity[i], ds.solid, ds.goal_index, starts, ds.voxel_m, speed, angle, repeats, device)
    st_m = voxel_to_metres(starts[:1], ds.origin_m, ds.voxel_m)
    g_m = voxel_to_metres(ds.goal_index, ds.origin_m, ds.voxel_m)
    for s in sources:
        if s.kind == TRAJECTORY:
            med, mn = median_time(lambda: s.trajectories(speed, angle, st_m, g_m), repeats * 20)
            t.rows.append(["path approximator, one trajectory (130 waypoints)", s.name, "metres (no grid)", med, mn])
    return t
