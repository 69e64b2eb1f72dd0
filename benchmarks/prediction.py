"""Prediction time of the shipped generators on each inference path, before and after.

    python benchmarks/prediction.py [--repeat 11] [--condition 260]

For the shipped PatchGAN at 64^3, the same model resized to the 128^3 grid, and the grown 128^3
model (``checkpoints/patchgan_grown``): one condition's prediction (slice model, 3D generator,
resize) on one thread, as an evaluation worker runs it, timed in rotation on every path in one
process:
- "per convolution": each convolution converted to channels-last and back, torch's trilinear
  resize, ATen's attention (``per_convolution_layout`` and ``sdpa_attention``);
- "blocks": whole blocks channels-last (``surrogates.cpu_kernels.channels_last``), ATen's attention;
- "blocks + attention": and the numba narrow-head attention (``surrogates.cpu_kernels.attention``);
- "now": and the first convolution of each upsampling block at the low resolution
  (``surrogates.cpu_kernels.subpixel``).
Prints the medians, the ratio of "now" to each, and the largest difference between the fields
of the first path and "now" (m/s).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    import torch

    from evaluation.score.sources import CheckpointSource
    from evaluation.report.timing import hardware_name
    from surrogates.data import load_dataset
    from surrogates.data.build import ensure_synthetic
    from surrogates.cpu_kernels.attention import sdpa_attention
    from surrogates.cpu_kernels.channels_last import per_convolution_layout
    from surrogates.cpu_kernels.subpixel import upsample_then_convolve

    def together(*ctxs):
        @contextlib.contextmanager
        def run():
            with contextlib.ExitStack() as stack:
                for c in ctxs:
                    stack.enter_context(c())
                yield

        return run

    paths = {
        "per convolution": together(per_convolution_layout, sdpa_attention, upsample_then_convolve),
        "blocks": together(sdpa_attention, upsample_then_convolve),
        "blocks + attention": upsample_then_convolve,
        "now": contextlib.nullcontext,
    }

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--condition", type=int, default=260)
    a = ap.parse_args()
    torch.set_num_threads(1)
    ck = ROOT / "checkpoints"
    cases = [
        (64, "PatchGAN", ck / "patchgan" / "model.ckpt"),
        (128, "PatchGAN resized to 128^3", ck / "patchgan" / "model.ckpt"),
        (128, "grown 128^3 PatchGAN", ck / "patchgan_grown" / "model.ckpt"),
    ]
    print(
        f"hardware: {hardware_name()}, torch {torch.__version__}, 1 thread; condition "
        f"{a.condition}, median of {a.repeat} rotations over the paths"
    )
    print(
        "| model | grid | "
        + " | ".join(f"{p} (s)" for p in paths)
        + " | "
        + " | ".join(f"now / {p}" for p in list(paths)[:-1])
        + " | max field difference (m/s) |"
    )
    print("|---|---|" + "---|" * (2 * len(paths)))
    for R in (64, 128):
        path = ROOT / "data" / f"synthetic_{R}.h5"
        ensure_synthetic(path, R)
        ds = load_dataset(path)
        try:
            truth, solid = np.asarray(ds.velocity[a.condition]), ds.solid
            speed, angle = float(ds.speed[a.condition]), float(ds.angle[a.condition])
            for res, name, volume in cases:
                if res != R:
                    continue
                if not volume.exists():
                    print(f"| {name} | {R}^3 | {volume} not found | | | |")
                    continue
                src = CheckpointSource(name, str(ck / "slice2d" / "model.ckpt"), str(volume))
                fields = {}
                for p, ctx in paths.items():
                    with ctx():
                        fields[p], _ = src.predict(speed, angle, R, truth, solid)
                times: dict[str, list[float]] = {p: [] for p in paths}
                order = list(paths)
                for k in range(a.repeat):
                    for p in order[k % len(order) :] + order[: k % len(order)]:  # rotated: no path always first
                        with paths[p]():
                            t0 = time.perf_counter()
                            src.predict(speed, angle, R, truth, solid)
                            times[p].append(time.perf_counter() - t0)
                med = {p: statistics.median(t) for p, t in times.items()}
                diff = np.abs(fields["now"] - fields[order[0]]).max()
                print(
                    f"| {name} | {R}^3 | "
                    + " | ".join(f"{med[p]:.3f}" for p in order)
                    + " | "
                    + " | ".join(f"{med['now'] / med[p]:.2f}" for p in order[:-1])
                    + f" | {diff:.1e} |"
                )
        finally:
            ds.close()


if __name__ == "__main__":
    main()
