"""A PatchGAN generator grown from R/2 to R: the trained R/2 model, resized, plus a learnt R^3 residual.

Progressive growing (Karras et al. 2018) fades a new, higher-resolution stage in beside the
upsampled output of the trained one. Here the fade-in is a residual that starts at exactly
zero, so before any step at R^3 the grown generator *is* the R/2 model resized trilinearly (the
shipped way to plan on the 128^3 grid), and training can only move it from there:

    out = 1 + up(base.out(f)) + head([up(f), up(base.out(f))]),   f = base.features(slices at R/2)

``up`` is trilinear x2 (align_corners False, as the pipeline's resize); ``head`` is two 3x3x3
convolutions at R^3 whose last layer is zero-initialised. Slices arrive at R (training data) or
at R/2 (the pipeline, which reads :attr:`slice_resolution`) and are area-averaged to R/2.
``train_base=False`` (the default) freezes the base: only the head learns, and the base runs
without recording gradients, so a 128^3 step costs the head's convolutions, not the whole network.

The base's tensors are named ``base.*``; ``init_from`` (``surrogates.warm_start``) fills them from
an R/2 PatchGAN checkpoint's ``generator.*``.
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn.functional as F
from torch import nn

from .conv import Conv3d
from .blocks import groups_for
from .patchgan import PatchGANGenerator


class GrownPatchGANGenerator(nn.Module):
    grows_from = "surrogates.networks.patchgan.PatchGANGenerator"  # what init_from may fill the base from
    base_prefix = "base."

    def __init__(self, resolution: int = 128, base_resolution: int = 64, head_channels: int = 8, train_base: bool = False, **base_kwargs):
        super().__init__()
        if resolution != 2 * base_resolution:
            raise ValueError(f"resolution {resolution}, base_resolution {base_resolution}: expected resolution = 2 x base_resolution (one growing step)")
        self.resolution, self.base_resolution = int(resolution), int(base_resolution)
        self.slice_resolution = self.base_resolution  # the pipeline feeds planes at this size
        self.train_base = bool(train_base)
        self.base = PatchGANGenerator(resolution=base_resolution, **base_kwargs)
        self.latent_dim = self.base.latent_dim
        if not self.train_base:
            self.base.requires_grad_(False)
        c = self.base.out[-1].in_channels
        self.head = nn.Sequential(
            Conv3d(c + 1, head_channels, 3, padding=1),
            nn.GroupNorm(groups_for(head_channels), head_channels),
            nn.SiLU(),
            Conv3d(head_channels, 1, 3, padding=1),
        )
        nn.init.zeros_(self.head[-1].weight)
        nn.init.zeros_(self.head[-1].bias)

    def _to_base(self, s: torch.Tensor) -> torch.Tensor:
        if s.shape[-1] == self.base_resolution:
            return s
        if s.shape[-1] != self.resolution:
            raise ValueError(f"slices of {tuple(s.shape[-2:])}: expected {self.resolution}^2 or {self.base_resolution}^2")
        return F.interpolate(s, size=(self.base_resolution,) * 2, mode="area")

    def forward(self, horizontal, vertical, speed, angle, z=None):
        """horizontal, vertical: (B, 1, R, R) or (B, 1, R/2, R/2) v / U; speed (B,) m/s; angle
        (B,) deg. Returns (B, 1, R, R, R) v / U."""
        grad = contextlib.nullcontext() if self.train_base else torch.no_grad()
        with grad:
            f = self.base.features(self._to_base(horizontal), self._to_base(vertical), speed, angle, z)
            coarse = self.base.out(f)
        up = F.interpolate(torch.cat([f, coarse], 1), size=(self.resolution,) * 3, mode="trilinear", align_corners=False)
        return 1.0 + up[:, -1:] + self.head(up)
