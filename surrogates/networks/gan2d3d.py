"""2D3DGAN with self-attention (3D), after Yousif et al., extended to R = 128.

Generator: two slice encoders to (R/8)^2 feature maps (16 x 16 at R = 128); cross-attention
between the two slices' tokens (each attends to the other); lift to an (R/8)^3 volume as the sum
of the horizontal map broadcast along z and the vertical map broadcast along y; FiLM from metadata
and latent; three upsampling blocks to R^3 with global 3D self-attention at R/4. Attention uses
scaled_dot_product_attention, so at R = 128 the 32^3-token attention never materialises its
32768 x 32768 matrix. Discriminator: 3D PatchGAN with a matching global self-attention at R/4.
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import (
    CrossAttention,
    about_freestream,
    ConditionEmbedding,
    FiLM,
    OutputHead,
    SelfAttention,
    SliceEncoder,
    UpBlock,
    maybe_checkpoint,
    n_upsamplings,
)
from .patchgan import PatchDiscriminator3D


class Gan2D3DGenerator(nn.Module):
    def __init__(
        self,
        resolution: int = 64,
        latent_dim: int = 128,
        embed_dim: int = 64,
        encoder_width: int = 16,
        encoder_max_width: int = 64,
        lift_channels: int = 64,
        min_channels: int = 8,
        attention_heads: int = 1,
        checkpoint_activations: bool = False,
    ):
        super().__init__()
        # recompute the upsampling blocks and the 3D attention in backward: at 128^3, batch 4,
        # training then fits in 16 GB (benchmarks/training.py --resolutions 128)
        self.checkpoint_activations = bool(checkpoint_activations)
        n_upsamplings(resolution)
        self.resolution, self.latent_dim = resolution, latent_dim
        m = resolution // 8
        if m < 2:
            raise ValueError(f"resolution: expected >= 16 for 2D3DGAN-SA, got {resolution}")
        self.enc_h = SliceEncoder(resolution, encoder_width, encoder_max_width, m, 64)
        self.enc_v = SliceEncoder(resolution, encoder_width, encoder_max_width, m, 64)
        ce = self.enc_h.channels
        self.h_from_v = CrossAttention(ce, ce, heads=4)
        self.v_from_h = CrossAttention(ce, ce, heads=4)
        self.lift_h = nn.Conv2d(ce, lift_channels, 1)
        self.lift_v = nn.Conv2d(ce, lift_channels, 1)
        self.embed = ConditionEmbedding(embed_dim)
        self.film = FiLM(embed_dim + latent_dim, lift_channels)
        chans = [max(min_channels, lift_channels >> k) for k in range(4)]
        self.blocks = nn.ModuleList(UpBlock(chans[k], chans[k + 1], dims=3, embed_dim=embed_dim) for k in range(3))
        self.attention = SelfAttention(chans[1], heads=attention_heads)  # after block 0: R/4
        self.out = OutputHead(chans[-1])

    def forward(self, horizontal, vertical, speed, angle, z=None):
        """horizontal, vertical: (B, 1, R, R) v / U; speed (B,) m/s; angle (B,) deg."""
        return about_freestream(self.out(self.features(horizontal, vertical, speed, angle, z)))

    def features(self, horizontal, vertical, speed, angle, z=None):
        """The last upsampling block's output, (B, C, R, R, R), before the output head (what a
        grown generator's R^3 head reads beside the resized field)."""
        B = speed.shape[0]
        if z is None:
            z = torch.randn(B, self.latent_dim, device=speed.device, dtype=horizontal.dtype)
        _, mh = self.enc_h(horizontal)  # (B, C, m, m) over (x, y)
        _, mv = self.enc_v(vertical)  # (B, C, m, m) over (x, z)
        th, tv = mh.flatten(2).transpose(1, 2), mv.flatten(2).transpose(1, 2)
        mh2 = self.h_from_v(mh, tv)
        mv2 = self.v_from_h(mv, th)
        x = self.lift_h(mh2).unsqueeze(-1) + self.lift_v(mv2).unsqueeze(-2)  # (B, C, m, m, m)
        e = self.embed(speed, angle)
        x = self.film(x, torch.cat([e, z], 1))
        ck = self.checkpoint_activations and self.training
        for k, blk in enumerate(self.blocks):
            x = maybe_checkpoint(ck, blk, x, e)
            if k == 0:
                x = maybe_checkpoint(ck, self.attention, x)
        return x


class Gan2D3DDiscriminator(PatchDiscriminator3D):
    """The 3D PatchGAN with its self-attention moved to R/4 (global over (R/4)^3 tokens), the
    token grid capped at ``max_attention_resolution``^3.

    R1 differentiates D's input gradient again, which only PyTorch's math attention kernel can,
    and it materialises the tokens x tokens matrix: 4096 tokens (16^3, R/4 at 64^3) cost about
    0.8 GB per sample, the 32768 of R/4 at 128^3 about 48 GB (64x). So at 128^3 the attention
    sits at R/8 (16^3 tokens) by default; 64^3 is unchanged.
    """

    def __init__(
        self,
        resolution: int = 64,
        base_channels: int = 16,
        max_channels: int = 128,
        spectral: bool = True,
        max_attention_resolution: int | None = 16,
    ):
        at = (
            resolution // 4 if max_attention_resolution is None else min(resolution // 4, int(max_attention_resolution))
        )
        super().__init__(resolution, base_channels, max_channels, attention_resolution=at, spectral=spectral)
