"""Cost of a checkpoint sweep per (checkpoint, condition), at 64^3 and 128^3 planning grids.

    python benchmarks/sweep.py [--checkpoint checkpoints/patchgan/model.ckpt] [--conditions 3]
    python benchmarks/sweep.py --end-to-end [--checkpoints 19] [--resolution 128] [--n-jobs 2]

``--end-to-end``: the wall time of a whole ``evaluate.py`` sweep as a user runs it
(benchmarks/sweep_end_to_end.py).

Times, in one process, the two kinds of job ``evaluate.py`` runs: the shared baselines of a
condition (current with its random tie-breaks, cfd, the paper's A*; computed once however many
checkpoints are swept) and one checkpoint on one condition (pipeline prediction, resize, exact
search, scoring, reconstruction scores). A sweep of N checkpoints over C conditions costs about
C x baselines + N x C x per-checkpoint, divided by ``eval.n_jobs``.

Then the stages of one (checkpoint, condition) job, each timed alone (median of the conditions), with the
paths they replaced timed beside them in the same run: torchmetrics' dense-kernel 3D SSIM (what
``field_scores`` called before) against ``surrogates.metrics.ssim_map`` with its in-place torch filters (the
path a gradient takes) and with the fused numba filters evaluation uses, and the wake mask computed per job
against the per-worker cache.

Paths that no longer exist, recorded with their commit (this script, this 2-core Intel Xeon, 3
conditions, a training run on the other core):

| at commit | 64^3 job | 64^3 baselines | 128^3 job | 128^3 baselines | 128^3 exact search | 128^3 SSIM |
|---|---|---|---|---|---|---|
| c157e0c (the issue's profile, idle) | 0.78 s | - | 4.68 s | 2.0 s | 0.57 s | 3.22 s (torchmetrics) |
| ed175a6 | 0.35 s | 0.18 s | 1.57 s | 1.66 s | 0.53 s | 0.30 s (in-place torch) |

and on the 2-core AMD EPYC (AVX2) of 2026-12-18, idle (every row after the first on the same day):

| at commit | 64^3 job | 64^3 baselines | 128^3 job | 128^3 baselines | 128^3 exact search | 128^3 SSIM (fused numba) |
|---|---|---|---|---|---|---|
| de24c47 (before batch-1 oneDNN, index gathers, allocator) | 0.34 s | 0.10 s | 0.95 s | 0.72 s | 0.44 s | 0.053 s |
| channels-last blocks | 0.14 s | 0.09 s | 0.54 s | 0.63 s | 0.29 s | 0.051 s |
| + treeless search, numba attention, low-res upsampling | 0.121-0.126 s | 0.08 s | 0.43 s | 0.57 s | 0.25 s | 0.069 s |
| + smaller bucket-pool chunks for many buckets | 0.112-0.115 s | 0.08 s | (README) | (README) | (README) | 0.069 s |

``benchmarks/planner.py`` times the search on its own against scipy's Dijkstra.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _t(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return time.perf_counter() - t0, out


def batched_generators(pipe, speeds, angles) -> float:
    """Seconds per condition when the slice model and the 3D generator take all the conditions in
    one call (zero latents; what batching predictions across conditions would save)."""
    import torch

    K = len(speeds)
    s, a = torch.tensor(speeds, dtype=torch.float32), torch.tensor(angles, dtype=torch.float32)
    with torch.no_grad():
        t0 = time.perf_counter()
        planes = pipe.slice_net(s, a, torch.zeros(K, pipe.slice_net.latent_dim))
        if planes.shape[-1] != pipe.resolution:
            planes = torch.nn.functional.interpolate(
                planes, size=(pipe.resolution,) * 2, mode="bilinear", align_corners=False
            )
        pipe.volume_net(planes[:, :1], planes[:, 1:], s, a, torch.zeros(K, pipe.volume_net.latent_dim))
        return (time.perf_counter() - t0) / K


def stage_table(ds, src, settings, indices) -> list[tuple[str, float, str]]:
    import numpy as np
    import torch
    from torchmetrics.functional.image import structural_similarity_index_measure

    from evaluation.score.path_columns import score_paths
    from evaluation.score.reconstruction import field_scores
    from planning import DragModel, FieldThresholds, condition_starts, exact, plan

    def drag_force(field, solid):
        return DragModel().force(field[~solid])

    from surrogates.data.regions import cached_wake_region_mask, wake_region_mask
    from surrogates.metrics import ssim_map
    from surrogates.cpu_kernels.channels_last import per_convolution_layout
    from surrogates.cpu_kernels.channels_last import aten_dispatch

    rows: dict[str, list[float]] = {}
    for i in indices:
        speed, angle = float(ds.speed[i]), float(ds.angle[i])
        truth, solid = ds.velocity[i], ds.solid
        starts = condition_starts(solid, speed, angle, settings.n_starts, settings.seed)
        thr = FieldThresholds.of(truth, solid, speed)
        with aten_dispatch():
            rows.setdefault("prediction, ATen's choice of convolution kernel (before)", []).append(
                _t(src.predict, speed, angle, ds.resolution, truth, solid)[0]
            )
        with per_convolution_layout():
            rows.setdefault(
                "prediction, oneDNN channels-last per convolution, converted back after each (before)", []
            ).append(_t(src.predict, speed, angle, ds.resolution, truth, solid)[0])
        t, (field, _) = _t(src.predict, speed, angle, ds.resolution, truth, solid)
        rows.setdefault(
            "prediction (slice model + 3D generator + resize), whole blocks channels-last on oneDNN (after)", []
        ).append(t)
        rows.setdefault("wake-region mask, per job (before)", []).append(
            _t(wake_region_mask, ds.resolution, angle, settings.wake_radius_m, ds.domain_m[0])[0]
        )
        cached_wake_region_mask(ds.resolution, angle, settings.wake_radius_m, ds.domain_m[0])
        rows.setdefault("wake-region mask, per-worker cache (after)", []).append(
            _t(cached_wake_region_mask, ds.resolution, angle, settings.wake_radius_m, ds.domain_m[0])[0]
        )
        wake = cached_wake_region_mask(ds.resolution, angle, settings.wake_radius_m, ds.domain_m[0])
        p = torch.from_numpy(np.where(solid, truth, field).astype(np.float32) / speed)[None, None]
        q = torch.from_numpy(np.asarray(truth, np.float32) / speed)[None, None]
        with torch.no_grad():
            rows.setdefault("reconstruction SSIM, torchmetrics 3D dense kernel (before)", []).append(
                _t(structural_similarity_index_measure, p, q, data_range=1.0, return_full_image=True)[0]
            )
            with torch.enable_grad():  # an input that wants a gradient takes the in-place torch filters
                rows.setdefault("reconstruction SSIM, separable ssim_map, torch in-place filters (before)", []).append(
                    _t(ssim_map, p.clone().requires_grad_(True), q)[0]
                )
            rows.setdefault("reconstruction SSIM, separable ssim_map, fused numba filters (after)", []).append(
                _t(ssim_map, p, q)[0]
            )
        rows.setdefault("all reconstruction scores (field_scores)", []).append(
            _t(field_scores, field / speed, np.asarray(truth) / speed, solid, wake)[0]
        )
        # before 0a88472 a predicted field's still voxels sent its search to the heap, and before
        # 7714071 the bucket search was plain Dijkstra: both timed here on the same field
        weight = exact.PLANE_BOUND_WEIGHT
        exact.PLANE_BOUND_WEIGHT = 0.0
        light = exact.choose_queue(drag_force(field, solid), np.array([1.0, 3**0.5]), field.shape)
        old_queue = "buckets" if light is not None and light[2] == 0 else "heap"
        rows.setdefault(
            f"exact search ({settings.n_starts} starts), plain Dijkstra, heap when a voxel is still (before)", []
        ).append(_t(plan, field, solid, ds.goal_index, starts, ds.voxel_m, queue=old_queue)[0])
        exact.PLANE_BOUND_WEIGHT = weight
        t, res = _t(plan, field, solid, ds.goal_index, starts, ds.voxel_m)
        rows.setdefault(
            f"exact search ({settings.n_starts} starts), A* on the x-plane bound, light voxels in the buckets (after)",
            [],
        ).append(t)
        rows.setdefault(f"scoring {settings.n_starts} paths on the truth", []).append(
            _t(score_paths, res.paths, truth, solid, ds.voxel_m, speed, thr)[0]
        )
    speeds, angles = [float(ds.speed[i]) for i in indices], [float(ds.angle[i]) for i in indices]
    batched_generators(src.pipeline, speeds, angles)  # warm-up at this batch size
    for _ in range(2):  # interleaved, the same calls but for the batch
        one = statistics.median(batched_generators(src.pipeline, [sp], [an]) for sp, an in zip(speeds, angles))
        rows.setdefault(f"generators, one condition per call (at {src.pipeline.resolution}^3)", []).append(one)
        rows.setdefault(f"generators, {len(indices)} conditions in one call, per condition", []).append(
            batched_generators(src.pipeline, speeds, angles)
        )
    return [(k, statistics.median(v), "") for k, v in rows.items()]


def main() -> None:
    from evaluation.score.benchmark import BenchmarkSettings, run_condition
    from evaluation.score.sources import CheckpointSource
    from evaluation.report.timing import hardware_name
    from evaluation.score.workers import retain_freed_memory
    from surrogates.data import load_dataset
    from surrogates.data.build import ensure_synthetic

    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=str(ROOT / "checkpoints" / "patchgan" / "model.ckpt"))
    ap.add_argument("--slice", default=str(ROOT / "checkpoints" / "slice2d" / "model.ckpt"))
    ap.add_argument("--conditions", type=int, default=3)
    ap.add_argument("--resolutions", default="64,128")
    a = ap.parse_args()
    print(f"hardware: {hardware_name()}")
    for R in (int(r) for r in a.resolutions.split(",")):
        data = ROOT / "data" / f"synthetic_{R}.h5"
        ensure_synthetic(data, R)
        settings = BenchmarkSettings(dataset=str(data), paper_heuristic=True)
        src = CheckpointSource("swept", a.slice, a.checkpoint)
        idx = [7, 260, 512][: a.conditions]
        with tempfile.TemporaryDirectory() as tmp:
            run_condition(settings, [src], tmp, idx[0], True)  # warm-up: numba, models, FID encoder
        timed = {}
        for retained in (False, True):  # glibc's default thresholds (before), then as evaluate.py runs
            retain_freed_memory(retained)
            base, per = [], []
            with tempfile.TemporaryDirectory() as tmp:
                for i in idx:
                    t0 = time.perf_counter()
                    run_condition(settings, [src], tmp, i, True, only=["current", "cfd", "cfd_paper_astar"])
                    t1 = time.perf_counter()
                    run_condition(settings, [src], tmp, i, True, only=["swept"])
                    t2 = time.perf_counter()
                    base.append(t1 - t0)
                    per.append(t2 - t1)
            timed[retained] = (sum(base) / len(base), sum(per) / len(per))
        (b0, p0), (b, p) = timed[False], timed[True]
        print(
            f"{R}^3, freed memory returned to the kernel (glibc default, before): baselines "
            f"{b0:.2f} s, one checkpoint {p0:.2f} s; "
            f"retained (after): {b:.2f} s, {p:.2f} s; after / before {b / b0:.2f}, {p / p0:.2f}"
        )
        print(
            f"{R}^3 planning grid: baselines {b:.3f} s per condition (shared), one checkpoint "
            f"{p:.3f} s per (checkpoint, condition); "
            f"ratio {p / b:.2f}; 20 checkpoints x 55 conditions on 2 jobs ~ {(55 * b + 20 * 55 * p) / 2 / 60:.1f} min"
        )
        ds = load_dataset(data)
        try:
            stages = stage_table(ds, src, settings, idx)
        finally:
            ds.close()
        print(f"\n| stage of one (checkpoint, condition) job at {R}^3, median of {len(idx)} conditions | seconds |")
        print("|---|---|")
        for name, secs, _ in stages:
            print(f"| {name} | {secs:.3f} |")
        d = dict((n, s) for n, s, _ in stages)
        after = d["reconstruction SSIM, separable ssim_map, fused numba filters (after)"]
        mask_ratio = d["wake-region mask, per-worker cache (after)"] / max(
            d["wake-region mask, per job (before)"], 1e-9
        )
        print(
            "SSIM after / torchmetrics: "
            f"{after / d['reconstruction SSIM, torchmetrics 3D dense kernel (before)']:.3f}; "
            "after / torch in-place separable: "
            f"{after / d['reconstruction SSIM, separable ssim_map, torch in-place filters (before)']:.3f}; "
            "wake mask after / before: "
            f"{mask_ratio:.4f}\n"
        )


if __name__ == "__main__":
    from modes import run_modes  # run as a script: benchmarks/ is on the path

    sys.exit(run_modes({"--end-to-end": "sweep_end_to_end"}, main))
