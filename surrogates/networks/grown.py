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

The base's tensors are named ``base.*``; ``init_from`` (``surrogates.training.warm_start``) fills them from
an R/2 PatchGAN checkpoint's ``generator.*``.

``masked_resize=True`` resizes the base's field without its solid voxels (normalised
interpolation: ``up(v * fluid) / up(fluid)``, plain ``up(v)`` where no fluid voxel is near). An R/2
voxel is solid when any of its eight R^3 voxels is (the 64^3 synthetic set's rule), so the thin
hull fills eight times its volume at R/2, and a plain resize drags the fluid voxels around it, the
bay's approach included, towards the solid's zero (docs/findings.md, "the resize itself"). The
mask is a buffer, ``fluid`` (1, 1, R/2, R/2, R/2), saved with the weights: training fills it from
the dataset's solid mask (:meth:`set_solid`); until then it is all fluid, and the resize plain.
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn.functional as F
from torch import nn

from .blocks import about_freestream, groups_for
from .gan2d3d import Gan2D3DGenerator
from .patchgan import PatchGANGenerator


def base_fluid(solid: torch.Tensor) -> torch.Tensor:
    """(R, R, R) bool solid mask -> (1, 1, R/2, R/2, R/2) float fluid mask at R/2: a voxel is solid
    when any of its eight R^3 voxels is (the rule the 64^3 synthetic set's voxelisation gives)."""
    return 1.0 - F.max_pool3d(torch.as_tensor(solid, dtype=torch.float32)[None, None], 2)


def trilinear(x: torch.Tensor, size: int) -> torch.Tensor:
    """(B, C, r, r, r) -> (B, C, size, size, size), trilinear, align_corners False (the pipeline's resize)."""
    return F.interpolate(x, size=(size,) * 3, mode="trilinear", align_corners=False)


def masked_upsample(x: torch.Tensor, fluid: torch.Tensor, size: int, resize=trilinear) -> torch.Tensor:
    """Trilinear resize of (B, C, r, r, r) to ``size``^3 without the solid voxels: ``up(x * fluid)
    / up(fluid)``, and plain ``up(x)`` where no fluid voxel contributes. fluid: (1, 1, r, r, r)."""
    fluid = fluid.to(x.dtype)
    weight = resize(fluid, size)
    return torch.where(weight > 1e-6, resize(x * fluid, size) / weight.clamp_min(1e-6), resize(x, size))


class GrownPatchGANGenerator(nn.Module):
    grows_from = "surrogates.networks.patchgan.PatchGANGenerator"  # what init_from may fill the base from
    base_prefix = "base."
    base_class = PatchGANGenerator

    def __init__(
        self,
        resolution: int = 128,
        base_resolution: int = 64,
        head_channels: int = 8,
        train_base: bool = False,
        masked_resize: bool = False,
        **base_kwargs,
    ):
        super().__init__()
        if resolution != 2 * base_resolution:
            raise ValueError(
                f"resolution {resolution}, base_resolution {base_resolution}: expected resolution "
                "= 2 x base_resolution (one growing step)"
            )
        self.resolution, self.base_resolution = int(resolution), int(base_resolution)
        self.slice_resolution = self.base_resolution  # the pipeline feeds planes at this size
        self.train_base = bool(train_base)
        self.masked_resize = bool(masked_resize)
        if self.masked_resize:
            self.register_buffer("fluid", torch.ones((1, 1) + (self.base_resolution,) * 3))
        self.base = self.base_class(resolution=base_resolution, **base_kwargs)
        self.latent_dim = self.base.latent_dim
        if not self.train_base:
            self.base.requires_grad_(False)
        c = self.base.out[-1].in_channels
        self.head = nn.Sequential(
            nn.Conv3d(c + 1, head_channels, 3, padding=1),
            nn.GroupNorm(groups_for(head_channels), head_channels),
            nn.SiLU(),
            nn.Conv3d(head_channels, 1, 3, padding=1),
        )
        self.resize = trilinear  # (x, size) -> x at size^3; the CPU kernels may swap in a faster one
        nn.init.zeros_(self.head[-1].weight)
        nn.init.zeros_(self.head[-1].bias)

    @property
    def wants_solid(self) -> bool:
        """Whether training must give it the grid's solid mask (:meth:`set_solid`)."""
        return self.masked_resize

    def set_solid(self, solid) -> None:
        """Fill :attr:`fluid` from the (R, R, R) bool solid mask of the R^3 grid (no-op without
        ``masked_resize``)."""
        if not self.masked_resize:
            return
        if tuple(solid.shape) != (self.resolution,) * 3:
            raise ValueError(
                f"solid mask of shape {tuple(solid.shape)}: expected ({self.resolution}, "
                f"{self.resolution}, {self.resolution}), the grown generator's grid"
            )
        self.fluid.copy_(base_fluid(solid))

    def _up(self, x: torch.Tensor) -> torch.Tensor:
        return self.resize(x, self.resolution)

    def head_input(self, f: torch.Tensor, coarse_up: torch.Tensor) -> torch.Tensor:
        """[up(f), up(coarse)] along channels: (B, C + 1, R, R, R)."""
        return torch.cat([self._up(f), coarse_up], 1)

    def _to_base(self, s: torch.Tensor) -> torch.Tensor:
        if s.shape[-1] == self.base_resolution:
            return s
        if s.shape[-1] != self.resolution:
            raise ValueError(
                f"slices of {tuple(s.shape[-2:])}: expected {self.resolution}^2 or {self.base_resolution}^2"
            )
        return F.interpolate(s, size=(self.base_resolution,) * 2, mode="area")

    def forward(self, horizontal, vertical, speed, angle, z=None):
        """horizontal, vertical: (B, 1, R, R) or (B, 1, R/2, R/2) v / U; speed (B,) m/s; angle
        (B,) deg. Returns (B, 1, R, R, R) v / U."""
        grad = contextlib.nullcontext() if self.train_base else torch.no_grad()
        with grad:
            f = self.base.features(self._to_base(horizontal), self._to_base(vertical), speed, angle, z)
            coarse = self.base.out(f)
        # coarse + 1 is the field; the 1 passes through the normalised interpolation unchanged
        coarse_up = (
            masked_upsample(coarse, self.fluid, self.resolution, self.resize)
            if self.masked_resize
            else self._up(coarse)
        )
        return about_freestream(coarse_up, self.head(self.head_input(f, coarse_up)))


class GrownGan2D3DGenerator(GrownPatchGANGenerator):
    """The 2D3DGAN-SA generator grown from R/2 to R the same way: the trained R/2 model (its
    cross-attention between the slices and its 3D self-attention at R/8 of the grown grid),
    resized, plus the zero-initialised R^3 residual head. Warm-started from an R/2 2D3DGAN-SA
    checkpoint; the attention never runs at R^3, so a 128^3 step costs the R/2 network and the head."""

    grows_from = "surrogates.networks.gan2d3d.Gan2D3DGenerator"
    base_class = Gan2D3DGenerator
