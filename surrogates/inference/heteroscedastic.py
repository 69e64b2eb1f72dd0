"""An ensemble member with a variance head (``surrogates.models.variance_head``): the head, checked
against its generator file, and the member's two fields mu - sigma and mu + sigma.

Kept apart from the head's module because it loads checkpoints, and the loader's module table
imports the head's class.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..checkpoints.loading import CheckpointError, load_module
from ..models.variance_head import VarianceHeadModule, file_sha256, sigma_points


def load_head(path: str | Path, base_ckpt: str | Path, role: str = "variance_head") -> VarianceHeadModule:
    """The head at ``path``, refused unless it was trained on the generator file ``base_ckpt``."""
    head = load_module(path, expect="VarianceHeadModule", role=role)
    want, got = head.hparams.get("base_sha256"), file_sha256(base_ckpt)
    if want != got:
        raise CheckpointError(
            f"{path} (given as {role}): a variance head of the generator with sha256 {str(want)[:16]}..., "
            f"but it is paired with {base_ckpt} ({got[:16]}...); train one with "
            f"model=variance_head model.base={base_ckpt}"
        )
    return head


def member_sigma_points(
    pipe, head: VarianceHeadModule, speed: float, angle: float, resolution: int | None
) -> np.ndarray:
    """One checkpoint's heteroscedastic member: its zero-latent field through ``pipe`` (a
    ``SurrogatePipeline``) and its head, as (2, R, R, R) float32 m/s fields at ``resolution``
    (mu - sigma, mu + sigma; the resize is the pipeline's)."""
    from ..cpu_kernels.upsampling import resize_trilinear

    if int(head.hparams.resolution) != pipe.resolution:
        raise ValueError(
            f"variance head of {head.hparams.resolution}^3 beside a {pipe.resolution}^3 generator ({pipe._where})"
        )
    mu, _ = pipe.predict_many(speed, angle, None, [None])
    pts = sigma_points(head, torch.from_numpy(mu).unsqueeze(1), speed, angle)
    if resolution is not None and int(resolution) != pts.shape[-1]:
        pts = resize_trilinear(pts, int(resolution))
    return pts[:, 0].float().numpy()
