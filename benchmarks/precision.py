"""SSIM of one (truth, truth + 2 % noise) pair of a dataset volume, in fp32 and inside autocast.

    python benchmarks/precision.py [--data data/synthetic_64.h5] [--speed 2.5 --angle 25]

Prints the training loss's SSIM (``surrogates.metrics.ssim``) and the logged metric's
(torchmetrics, as ``val/ssim`` is updated in the module: under ``full_precision``) for fp32,
bf16 and fp16 autocast on this CPU, plus torchmetrics called bare under autocast (what the
module logged before the guard). Units: v / U, data range 1.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from torchmetrics.functional.image import structural_similarity_index_measure as tm_ssim

from surrogates import metrics as L
from surrogates.data import load_dataset


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="data/synthetic_64.h5")
    ap.add_argument("--speed", type=float, default=2.5)
    ap.add_argument("--angle", type=float, default=25.0)
    a = ap.parse_args(argv)
    ds = load_dataset(a.data)
    try:
        i = ds.condition_index(a.speed, a.angle)
        truth = np.asarray(ds.velocity[i], np.float32) / float(ds.speed[i])
    finally:
        ds.close()
    rng = np.random.default_rng(0)
    t = torch.from_numpy(truth)[None, None]
    p = t + 0.02 * torch.from_numpy(rng.standard_normal(truth.shape).astype(np.float32))

    def row(ctx_dtype):
        ctx = torch.autocast("cpu", dtype=ctx_dtype) if ctx_dtype else torch.autocast("cpu", enabled=False)
        with ctx:
            loss = float(L.ssim(p, t))
            bare = float(tm_ssim(p, t, data_range=1.0))
            with L.full_precision(t):
                guarded = float(tm_ssim(p, t, data_range=1.0))
        return loss, guarded, bare

    print(f"{a.data}, condition U = {a.speed} m/s, theta = {a.angle} deg, {truth.shape[0]}^3, truth + 2 % noise")
    print(
        "| precision | surrogates.metrics.ssim | torchmetrics SSIM (as logged) | "
        "torchmetrics SSIM, bare under autocast |"
    )
    print("|---|---|---|---|")
    for name, dt in (("fp32", None), ("bf16 autocast", torch.bfloat16), ("fp16 autocast", torch.float16)):
        print(f"| {name} | " + " | ".join(f"{v:.4f}" for v in row(dt)) + " |")


if __name__ == "__main__":
    main()
