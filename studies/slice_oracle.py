"""How much of a 3D model's error is its slice model's? The same 3D checkpoint fed the truth's planes.

    python -m studies.slice_oracle --checkpoint checkpoints/patchgan_grown_rans/model.ckpt \
        --dataset datasets/rans/rans_128.h5 [--conditions val] [--slice-ckpt checkpoints/slice2d/model.ckpt]

The 3D models are trained on the true horizontal and vertical planes of each condition and, in the
pipeline, fed the slice model's planes (docs/evaluation.md). This study scores, with
``evaluate.py``'s own benchmark, report and conditions (36 starts, 3 random tie-breaks), the
checkpoint as the pipeline runs it beside ``<name>_truth_slices``: the same 3D generator (zero
latent) fed the truth's own planes (v / U) of the condition. The gap between the two rows is what
a perfect slice model would add; the second row is not a surrogate (it reads the truth).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from evaluation.score.sources import CheckpointSource


@dataclass
class TruthSlicesSource(CheckpointSource):
    """The checkpoint's 3D generator fed the truth's planes instead of the slice model's."""

    def __post_init__(self):
        super().__post_init__()
        self.fingerprint += "-truth-slices"

    def predict(self, speed, angle, resolution, truth, solid):
        import torch

        from surrogates.data.slices import axis_slices

        net = self.pipeline.volume_net  # loaded before the clock starts, as the pipeline row's is
        t0 = time.perf_counter()
        vol = torch.from_numpy(np.asarray(truth, np.float32) / np.float32(speed))[None, None]
        h, v = axis_slices(vol)
        s, a = torch.tensor([float(speed)]), torch.tensor([float(angle)])
        with torch.no_grad():
            out = net(h.contiguous(), v.contiguous(), s, a, torch.zeros(1, net.latent_dim)).float()
        out = (out * float(speed)).clamp_min(0.0)[0, 0].numpy()
        if out.shape != np.shape(truth):
            raise ValueError(
                f"{self.volume_ckpt}: the generator's grid {out.shape} differs from the planning grid {np.shape(truth)}"
            )
        return out, time.perf_counter() - t0


def truth_slices_row(checkpoint_rows):
    """The first checkpoint row with its slice model's planes replaced by the truth's."""
    b = checkpoint_rows[0]
    return [TruthSlicesSource(f"{b.name}_truth_slices", b.slice_ckpt, b.volume_ckpt)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", default="checkpoints/patchgan_grown_rans/model.ckpt")
    ap.add_argument("--slice-ckpt", default="checkpoints/slice2d/model.ckpt")
    ap.add_argument("--dataset", default="datasets/rans/rans_128.h5")
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--conditions", default="val", help="val (default), test or train")
    ap.add_argument("--run-name", default="slice_oracle")
    ap.add_argument("--n-jobs", type=int, default=1)
    args = ap.parse_args()

    from studies.extra_rows import evaluate_with_rows

    print(
        evaluate_with_rows(
            truth_slices_row,
            args.dataset,
            args.resolution,
            args.checkpoint,
            args.run_name,
            args.conditions,
            args.n_jobs,
            ["build_if_missing=false", f"slice_ckpt={args.slice_ckpt}", "fid_encoder=null"],
        )
    )


if __name__ == "__main__":
    main()
