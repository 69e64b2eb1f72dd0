"""Slice model ("Model 4"): SAGAN-style generator and PatchGAN discriminator for the two planes.

Generator: (U, theta) embedding + 64-d latent -> (B, 2, R, R): channel 0 the horizontal plane
z = 0, channel 1 the vertical plane y = 0, both v / U. Discriminator: conditional PatchGAN with
spectral norm and self-attention -> (B, 1, R/8, R/8) logits.
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import (
    ConditionEmbedding,
    about_freestream,
    SelfAttention,
    UpBlock,
    groups_for,
    maybe_sn,
    n_upsamplings,
    normalise_condition,
)


class SliceGenerator(nn.Module):
    def __init__(
        self,
        resolution: int = 64,
        latent_dim: int = 64,
        embed_dim: int = 64,
        base_channels: int = 128,
        min_channels: int = 16,
        attention_resolution: int | None = None,
    ):
        super().__init__()
        self.resolution, self.latent_dim = resolution, latent_dim
        n = n_upsamplings(resolution)
        self.embed = ConditionEmbedding(embed_dim)
        self.fc = nn.Linear(latent_dim + embed_dim, base_channels * 16)
        chans = [max(min_channels, base_channels >> k) for k in range(n + 1)]
        self.blocks = nn.ModuleList(UpBlock(chans[k], chans[k + 1], dims=2, embed_dim=embed_dim) for k in range(n))
        att_res = attention_resolution or max(8, resolution // 4)
        # output resolution of block k is 4 * 2^(k+1)
        self.attention_after = next((k for k in range(n) if 4 * 2 ** (k + 1) >= att_res), n - 1)
        self.attention = SelfAttention(chans[self.attention_after + 1])
        self.out = nn.Sequential(
            nn.GroupNorm(groups_for(chans[-1]), chans[-1]), nn.SiLU(), nn.Conv2d(chans[-1], 2, 3, padding=1)
        )
        self.base_channels = base_channels

    def forward(self, speed: torch.Tensor, angle: torch.Tensor, z: torch.Tensor | None = None) -> torch.Tensor:
        B = speed.shape[0]
        if z is None:
            z = torch.randn(B, self.latent_dim, device=speed.device, dtype=speed.dtype)
        e = self.embed(speed, angle)
        x = self.fc(torch.cat([z, e], 1)).view(B, self.base_channels, 4, 4)
        for k, blk in enumerate(self.blocks):
            x = blk(x, e)
            if k == self.attention_after:
                x = self.attention(x)
        return about_freestream(self.out(x))


class SliceDiscriminator(nn.Module):
    """PatchGAN over the two planes, conditioned by four constant (U, theta) feature planes."""

    def __init__(
        self,
        resolution: int = 64,
        base_channels: int = 32,
        max_channels: int = 256,
        n_layers: int = 3,
        spectral: bool = True,
    ):
        super().__init__()
        mods, widths = [], []
        prev, c = 2 + 4, base_channels
        for _ in range(n_layers):
            mods.append(
                nn.Sequential(maybe_sn(nn.Conv2d(prev, c, 4, stride=2, padding=1), spectral), nn.LeakyReLU(0.2))
            )
            widths.append(c)
            prev, c = c, min(max_channels, c * 2)
        self.convs = nn.ModuleList(mods)
        self.attention_index = min(1, n_layers - 1)  # after the second layer, at R/4
        self.attention = SelfAttention(widths[self.attention_index], sn=spectral)
        self.head = maybe_sn(nn.Conv2d(prev, 1, 3, padding=1), spectral)

    def forward(self, slices: torch.Tensor, speed: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
        B, _, H, W = slices.shape
        cond = normalise_condition(speed, angle).view(B, 4, 1, 1).expand(B, 4, H, W).to(slices.dtype)
        x = torch.cat([slices - 1.0, cond], 1)
        for i, conv in enumerate(self.convs):
            x = conv(x)
            if i == self.attention_index:
                x = self.attention(x)
        return self.head(x)
