"""How much of the benefit lost at 128^3 is the 64^3 -> 128^3 resize itself?

    python -m studies.resize_ceiling [--checkpoint checkpoints/patchgan/model.ckpt] [--conditions test]

Scores four extra rows beside a 64^3 checkpoint on the 128^3 planning grid, with ``evaluate.py``'s
own benchmark, report and conditions (held-out by default; 36 starts, 3 random tie-breaks):

* ``<name>``: the checkpoint as shipped, its 64^3 field resized trilinearly (the pipeline's way);
* ``<name>_masked``: the same field resized without its solid voxels
  (``surrogates.networks.grown.masked_upsample``; a 64^3 voxel is solid when any of its eight
  128^3 voxels is, which is exactly the 64^3 synthetic set's mask);
* ``<name>_truth_plain`` / ``<name>_truth_masked``: the 128^3 *truth*, averaged over the fluid
  128^3 voxels of each 64^3 voxel (a cell average, as the 64^3 set holds) and resized back, each
  way. No 64^3 model resized can beat its resize's truth row by more than luck: it is the ceiling
  of the resize route, per angle bin.

The checkpoint only supplies the names and the held-out split (and the first two rows' fields).
Writes the report under ``outputs/evaluate/<run name>/`` as ``evaluate.py`` does.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from evaluation.score.sources import CheckpointSource

MODES = ("masked", "truth_plain", "truth_masked")


@dataclass
class ResizedSource(CheckpointSource):
    """A 64^3 field resized to the planning grid: the checkpoint's (``masked``) or the truth's
    cell average (``truth_*``), resized plainly or without solid voxels."""

    mode: str = "masked"

    def __post_init__(self):
        super().__post_init__()
        self.fingerprint += "-resize-" + self.mode

    def predict(self, speed, angle, resolution, truth, solid):
        import torch
        import torch.nn.functional as F

        from surrogates.cpu_kernels.upsampling import resize_trilinear
        from surrogates.networks.grown import base_fluid, masked_upsample

        t0 = time.perf_counter()
        fluid = base_fluid(solid)
        if self.mode.startswith("truth"):
            fine_fluid = torch.from_numpy(~solid).float()[None, None]
            v = torch.from_numpy(np.where(solid, 0.0, truth).astype(np.float32))[None, None]
            coarse = F.avg_pool3d(v, 2) / F.avg_pool3d(fine_fluid, 2).clamp_min(1e-6) * fluid
        else:
            coarse = torch.from_numpy(self.pipeline.predict(speed, angle, None).velocity)[None, None]
        if self.mode.endswith("masked"):
            out = masked_upsample(coarse, fluid, int(resolution), resize_trilinear)
        else:
            out = F.interpolate(coarse, size=(int(resolution),) * 3, mode="trilinear", align_corners=False)
        return out[0, 0].numpy(), time.perf_counter() - t0


def resized_rows(checkpoint_rows):
    """The first checkpoint row run at a coarser grid and resized back, one row per mode."""
    b = checkpoint_rows[0]
    return [ResizedSource(f"{b.name}_{m}", b.slice_ckpt, b.volume_ckpt, mode=m) for m in MODES]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", default="checkpoints/patchgan/model.ckpt")
    ap.add_argument("--dataset", default="data/synthetic_128.h5")
    ap.add_argument("--conditions", default="test", help="test (held-out, default) or val")
    ap.add_argument("--run-name", default="resize_ceiling")
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args()

    from studies.extra_rows import evaluate_with_rows

    print(
        evaluate_with_rows(
            resized_rows, args.dataset, 128, args.checkpoint, args.run_name, args.conditions, args.n_jobs
        )
    )


if __name__ == "__main__":
    main()
