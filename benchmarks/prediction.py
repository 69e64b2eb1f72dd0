"""Prediction time of the shipped generators before and after whole-block channels-last inference.

    python benchmarks/prediction.py [--repeat 11] [--condition 260]

For the shipped PatchGAN at 64^3, the same model resized to the 128^3 grid, and the grown 128^3
model (``checkpoints/patchgan_grown``): one condition's prediction (slice model, 3D generator,
resize) on one thread, as an evaluation worker runs it, timed alternately with the path before
(``surrogates.networks.channels_last.per_convolution_layout``: each convolution converted to
channels-last and back, torch's trilinear resize) in one process. Prints the medians, their ratio
and the largest difference between the two fields (m/s).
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

    from evaluation.sources import CheckpointSource
    from evaluation.timing import hardware_name
    from surrogates.data import load_dataset
    from surrogates.data.build import ensure_synthetic
    from surrogates.networks.channels_last import per_convolution_layout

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
    print(f"hardware: {hardware_name()}, torch {torch.__version__}, 1 thread; condition {a.condition}, median of {a.repeat} alternating pairs")
    print("| model | grid | before (s) | after (s) | after / before | max field difference (m/s) |")
    print("|---|---|---|---|---|---|")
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
                with per_convolution_layout():
                    before, _ = src.predict(speed, angle, R, truth, solid)
                after, _ = src.predict(speed, angle, R, truth, solid)
                old, new = [], []
                for k in range(a.repeat):
                    for is_old in ((True, False) if k % 2 else (False, True)):
                        with per_convolution_layout() if is_old else contextlib.nullcontext():
                            t0 = time.perf_counter()
                            src.predict(speed, angle, R, truth, solid)
                            (old if is_old else new).append(time.perf_counter() - t0)
                b, n = statistics.median(old), statistics.median(new)
                print(f"| {name} | {R}^3 | {b:.3f} | {n:.3f} | {n / b:.2f} | {np.abs(after - before).max():.1e} |")
        finally:
            ds.close()


if __name__ == "__main__":
    main()
