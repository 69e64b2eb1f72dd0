"""How much of an ensemble's spread is the latent's? python -m studies.latent_share CKPT... [--latents 8]

For each of the first --conditions held-out conditions of the dataset (the checkpoints' recorded
test split): the per-voxel standard deviation (in units of U) over K latent samples of each
checkpoint, and over the checkpoints (zero latent), averaged over the wake region
(``surrogates.data.regions``) and over the traversable volume. Prints both and their ratio.
"""

from __future__ import annotations

import argparse

import numpy as np

from evaluation.score.conditions import Provenance, condition_splits
from surrogates.data import load_dataset
from surrogates.data.regions import cached_wake_region_mask
from surrogates.cli import whole
from surrogates.inference.pipeline import SurrogatePipeline


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("ckpt", nargs="+")
    ap.add_argument("--slice", default="checkpoints/slice2d/model.ckpt")
    ap.add_argument("--dataset", default="data/synthetic_64.h5")
    ap.add_argument("--latents", type=whole(1, 1024), default=8)
    ap.add_argument("--conditions", type=whole(1, 100000), default=10)
    a = ap.parse_args()
    ds = load_dataset(a.dataset)
    splits = condition_splits([Provenance.of(p) for p in a.ckpt], ds.source, ds.speed, ds.angle)
    idx = np.flatnonzero(splits == "test")[: a.conditions]
    pipes = [SurrogatePipeline(a.slice, p, allow_extrapolation=True) for p in a.ckpt]
    free = ~ds.solid
    lat_w, ck_w, lat_all, ck_all = [], [], [], []
    for i in idx:
        U, th = float(ds.speed[i]), float(ds.angle[i])
        wake = cached_wake_region_mask(ds.resolution, th, 10.0, float(ds.domain_m[0])) & free
        lat = np.stack(
            [[p.predict(U, th, ds.resolution, latent_seed=z).velocity / U for z in range(a.latents)] for p in pipes]
        )  # (C, K, R, R, R)
        zero = np.stack([p.predict(U, th, ds.resolution).velocity / U for p in pipes])  # (C, R, R, R)
        lat_sd = lat.std(1).mean(0)  # latent spread, averaged over checkpoints
        ck_sd = zero.std(0)
        lat_w.append(lat_sd[wake].mean())
        ck_w.append(ck_sd[wake].mean())
        lat_all.append(lat_sd[free].mean())
        ck_all.append(ck_sd[free].mean())
    print(
        f"{len(idx)} held-out conditions of {a.dataset}, {len(pipes)} checkpoints, "
        f"{a.latents} latents each; mean per-voxel standard deviation in units of U"
    )
    print(
        f"wake region: latent {np.mean(lat_w):.5f}, across checkpoints "
        f"{np.mean(ck_w):.5f}, latent / checkpoints {np.mean(lat_w) / np.mean(ck_w):.3f}"
    )
    print(
        f"traversable volume: latent {np.mean(lat_all):.5f}, across checkpoints "
        f"{np.mean(ck_all):.5f}, latent / checkpoints "
        f"{np.mean(lat_all) / np.mean(ck_all):.3f}"
    )


if __name__ == "__main__":
    main()
