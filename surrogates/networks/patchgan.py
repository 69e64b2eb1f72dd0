"""Regularised PatchGAN GradNorm (3D): slice encoders + metadata + latent -> R^3 volume.

Generator: two 2D slice encoders (512-d vectors and feature-map tokens), a metadata embedding and
a 128-d latent are concatenated; a small two-stage projection (bottleneck, then 4^3 x C) starts
the volume, log2(R/4) upsampling blocks with 3x3x3 convolutions grow it to R^3, FiLM from the
metadata modulates the first three blocks, and 3D cross-attention at R/4 lets every voxel attend
to the slice tokens. Output (B, 1, R, R, R), v / U. Discriminator: 3D PatchGAN with spectral norm
and one 3D self-attention layer, (B, 1, 4, 4, 4) logits. "GradNorm" is the R1 penalty and
gradient clipping applied in training.
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import (
    about_freestream,
    ConditionEmbedding,
    CrossAttention,
    OutputHead,
    SelfAttention,
    SliceEncoder,
    UpBlock,
    maybe_checkpoint,
    maybe_sn,
    n_upsamplings,
    normalise_condition,
)


class PatchGANGenerator(nn.Module):
    def __init__(
        self,
        resolution: int = 64,
        latent_dim: int = 128,
        embed_dim: int = 64,
        slice_vector_dim: int = 512,
        encoder_width: int = 16,
        encoder_max_width: int = 128,
        token_map_size: int = 16,
        bottleneck_dim: int = 256,
        start_channels: int = 16,
        base_channels: int = 64,
        min_channels: int = 8,
        film_blocks: int = 3,
        cross_attention: bool = True,
        attention_heads: int = 4,
        checkpoint_activations: bool = False,
    ):
        super().__init__()
        self.checkpoint_activations = bool(checkpoint_activations)  # recompute blocks in backward
        self.resolution, self.latent_dim, self.base_channels = resolution, latent_dim, base_channels
        n = n_upsamplings(resolution)
        tok = min(token_map_size, max(4, resolution // 4))
        self.enc_h = SliceEncoder(resolution, encoder_width, encoder_max_width, tok, slice_vector_dim)
        self.enc_v = SliceEncoder(resolution, encoder_width, encoder_max_width, tok, slice_vector_dim)
        self.embed = ConditionEmbedding(embed_dim)
        cat = 2 * slice_vector_dim + embed_dim + latent_dim
        # Kept small: cat -> bottleneck -> start_channels x 4^3, then a 1x1x1 convolution widens
        # it to base_channels (a plain cat -> 256 x 4^3 linear would hold most of the network).
        self.project = nn.Sequential(
            nn.Linear(cat, bottleneck_dim), nn.SiLU(), nn.Linear(bottleneck_dim, start_channels * 64)
        )
        self.widen = nn.Conv3d(start_channels, base_channels, 1)
        self.start_channels = start_channels
        chans = [max(min_channels, base_channels >> k) for k in range(n + 1)]
        self.blocks = nn.ModuleList(
            UpBlock(chans[k], chans[k + 1], dims=3, embed_dim=embed_dim if k < film_blocks else None) for k in range(n)
        )
        # block k outputs 4 * 2^(k+1); cross-attention where that equals R/4
        self.attention_after = max(0, n - 3)
        self.cross = (
            CrossAttention(chans[self.attention_after + 1], self.enc_h.channels, attention_heads)
            if cross_attention
            else None
        )
        self.out = OutputHead(chans[-1])

    def forward(self, horizontal, vertical, speed, angle, z=None):
        """horizontal, vertical: (B, 1, R, R) v / U; speed (B,) m/s; angle (B,) deg."""
        return about_freestream(self.out(self.features(horizontal, vertical, speed, angle, z)))

    def features(self, horizontal, vertical, speed, angle, z=None):
        """The last upsampling block's output, (B, C, R, R, R), before the output head."""
        B = speed.shape[0]
        if z is None:
            z = torch.randn(B, self.latent_dim, device=speed.device, dtype=horizontal.dtype)
        vh, mh = self.enc_h(horizontal)
        vv, mv = self.enc_v(vertical)
        e = self.embed(speed, angle)
        x = self.widen(self.project(torch.cat([vh, vv, e, z], 1)).view(B, self.start_channels, 4, 4, 4))
        tokens = torch.cat([mh.flatten(2), mv.flatten(2)], 2).transpose(1, 2)
        ck = self.checkpoint_activations and self.training
        for k, blk in enumerate(self.blocks):
            x = maybe_checkpoint(ck, blk, x, e)
            if self.cross is not None and k == self.attention_after:
                x = maybe_checkpoint(ck, self.cross, x, tokens)
        return x


class PatchDiscriminator3D(nn.Module):
    """3D PatchGAN: stride-2 convolutions from R^3 to 4^3 logits, spectral norm, one self-attention."""

    def __init__(
        self,
        resolution: int = 64,
        base_channels: int = 16,
        max_channels: int = 128,
        attention_resolution: int = 8,
        spectral: bool = True,
    ):
        super().__init__()
        n = n_upsamplings(resolution)
        mods, prev, c = [], 1 + 4, base_channels
        self.attention_index = None
        res = resolution
        for i in range(n):
            mods.append(
                nn.Sequential(maybe_sn(nn.Conv3d(prev, c, 4, stride=2, padding=1), spectral), nn.LeakyReLU(0.2))
            )
            res //= 2
            if self.attention_index is None and res <= attention_resolution:
                self.attention_index = i
                self.attention = SelfAttention(c, sn=spectral)
            prev, c = c, min(max_channels, c * 2)
        self.convs = nn.ModuleList(mods)
        self.head = maybe_sn(nn.Conv3d(prev, 1, 3, padding=1), spectral)

    def forward(self, volume, speed, angle):
        B = volume.shape[0]
        R = volume.shape[-3:]
        cond = normalise_condition(speed, angle).view(B, 4, 1, 1, 1).expand(B, 4, *R).to(volume.dtype)
        x = torch.cat([volume - 1.0, cond], 1)
        for i, conv in enumerate(self.convs):
            x = conv(x)
            if i == self.attention_index:
                x = self.attention(x)
        return self.head(x)
