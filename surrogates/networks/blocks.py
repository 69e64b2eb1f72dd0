"""Building blocks shared by the surrogate networks.

Attention is computed with ``torch.nn.functional.scaled_dot_product_attention``, which
on CPU and GPU uses fused kernels that never materialise the (tokens x tokens) matrix; the paper's
2D3DGAN-SA needed 25.7 GB for that matrix at 32^3 tokens. In float32 CPU inference the
cross-attention's narrow heads take a numba kernel instead (:mod:`surrogates.cpu_kernels.attention`), which keeps
one query's row of scores at a time. This package is plain torch: the CPU kernels are swapped into
a built model by :func:`surrogates.cpu_kernels.install.install_cpu_kernels`.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.parametrizations import spectral_norm


SPEED_CENTRE, SPEED_SCALE = 2.55, 1.45  # m/s: maps the paper's 0.1-5.0 m/s to about [-1, 1]
ANGLE_SCALE = 30.0  # deg


def about_freestream(*residuals: torch.Tensor) -> torch.Tensor:
    """v / U = 1 + the sum of ``residuals`` (each (B, 1, ...) v / U), always summed in float32.

    Under bf16 autocast a residual comes out of its convolution in bf16, and ``1.0 + r`` stays
    bf16: near 1 its step is 2^-7 = 0.0078 U (0.0039 U just below 1), coarser than the RANS wake's
    deficit at 128^3 (a shear layer of a few hundredths of U), so the loss saw the field rounded to
    a handful of levels. The residuals themselves are small and keep bf16's relative precision.
    """
    out = residuals[0].float()
    for r in residuals[1:]:
        out = out + r.float()
    return 1.0 + out


def normalise_condition(speed: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """(B,) speed m/s and (B,) angle deg -> (B, 4) features [U_n, theta_n, sin theta, cos theta]."""
    th = torch.deg2rad(angle)
    return torch.stack([(speed - SPEED_CENTRE) / SPEED_SCALE, angle / ANGLE_SCALE, torch.sin(th), torch.cos(th)], dim=1)


class ConditionEmbedding(nn.Module):
    """(U, theta) -> (B, dim) embedding through a small MLP."""

    def __init__(self, dim: int = 64):
        super().__init__()
        self.dim = dim
        self.net = nn.Sequential(nn.Linear(4, dim), nn.SiLU(), nn.Linear(dim, dim))

    def forward(self, speed: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
        return self.net(normalise_condition(speed, angle))


def maybe_sn(module: nn.Module, use: bool) -> nn.Module:
    return spectral_norm(module) if use else module


def groups_for(channels: int) -> int:
    for g in (8, 4, 2, 1):
        if channels % g == 0:
            return g
    return 1


class FiLM(nn.Module):
    """Feature-wise linear modulation: x * (1 + gamma(e)) + beta(e), per channel."""

    def __init__(self, embed_dim: int, channels: int):
        super().__init__()
        self.proj = nn.Linear(embed_dim, 2 * channels)
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    def forward(self, x: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
        gamma, beta = self.proj(e).chunk(2, dim=1)
        shape = (x.shape[0], x.shape[1]) + (1,) * (x.dim() - 2)
        return x * (1 + gamma.view(shape)) + beta.view(shape)


class SelfAttention(nn.Module):
    """Global multi-head self-attention over every position of a 2D or 3D feature map.

    x: (B, C, *spatial) -> same shape; output = x + gamma * attention(x), gamma starting at 0
    (SAGAN) so a freshly initialised network is purely convolutional. Queries, keys and values
    share the head width C / heads: SAGAN's narrower C/8 queries would make
    scaled_dot_product_attention fall back to the kernel that materialises the N x N matrix
    (9.2 GB at 32^3 tokens on CPU, measured), while equal widths use the fused flash kernel.
    """

    def __init__(self, channels: int, heads: int = 1, sn: bool = False):
        super().__init__()
        while channels % heads:
            heads -= 1
        self.heads = heads
        self.qkv = maybe_sn(nn.Linear(channels, 3 * channels, bias=False), sn)
        self.gamma = nn.Parameter(torch.zeros(()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, C = x.shape[:2]
        h = self.heads
        t = x.flatten(2).transpose(1, 2)  # (B, N, C)
        q, k, v = (u.reshape(B, -1, h, C // h).transpose(1, 2) for u in self.qkv(t).chunk(3, dim=-1))
        out = F.scaled_dot_product_attention(q, k, v)
        out = out.transpose(1, 2).reshape(B, -1, C).transpose(1, 2).reshape(x.shape)
        return x + self.gamma * out


class CrossAttention(nn.Module):
    """Queries from a feature map x (B, C, *spatial), keys/values from tokens (B, M, Ct)."""

    def __init__(self, channels: int, token_dim: int, heads: int = 4):
        super().__init__()
        while channels % heads:
            heads -= 1
        self.heads = heads
        self.norm = nn.GroupNorm(groups_for(channels), channels)
        self.q = nn.Linear(channels, channels, bias=False)
        self.kv = nn.Linear(token_dim, 2 * channels, bias=False)
        self.out = nn.Linear(channels, channels)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)
        self.attend = F.scaled_dot_product_attention  # (q, k, v) -> out; the CPU kernels may swap in a faster one

    def forward(self, x: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        B, C = x.shape[:2]
        h = self.heads
        t = self.norm(x).flatten(2).transpose(1, 2)
        q = self.q(t).view(B, -1, h, C // h).transpose(1, 2)
        k, v = self.kv(tokens).chunk(2, dim=-1)
        k = k.reshape(B, -1, h, C // h).transpose(1, 2)
        v = v.reshape(B, -1, h, C // h).transpose(1, 2)
        out = self.attend(q, k, v).transpose(1, 2).reshape(B, -1, C)
        return x + self.out(out).transpose(1, 2).view_as(x)


class UpBlock(nn.Module):
    """x2 upsampling then two 3x3(x3) convolutions with GroupNorm and a residual path.

    Nearest-neighbour upsampling followed by a convolution avoids the checkerboard artefacts of
    strided transposed convolutions (Odena et al. 2016). Optional FiLM from an embedding.
    """

    def __init__(self, cin: int, cout: int, dims: int = 3, embed_dim: int | None = None):
        super().__init__()
        Conv = nn.Conv3d if dims == 3 else nn.Conv2d
        self.dims = dims
        self.conv1 = Conv(cin, cout, 3, padding=1)
        self.norm1 = nn.GroupNorm(groups_for(cout), cout)
        self.conv2 = Conv(cout, cout, 3, padding=1)
        self.norm2 = nn.GroupNorm(groups_for(cout), cout)
        self.skip = Conv(cin, cout, 1) if cin != cout else nn.Identity()
        self.film = FiLM(embed_dim, cout) if embed_dim else None

    def forward(self, x: torch.Tensor, e: torch.Tensor | None = None) -> torch.Tensor:
        x = F.interpolate(x, scale_factor=2, mode="nearest")
        h = F.silu(self.norm1(self.conv1(x)))
        h = self.norm2(self.conv2(h))
        if self.film is not None:
            h = self.film(h, e)
        return F.silu(h + self.skip(x))


class OutputHead(nn.Sequential):
    """GroupNorm, SiLU, then a 3x3x3 convolution to ``cout`` channels: a generator's last layers,
    (B, C, D, H, W) -> (B, cout, D, H, W). State-dict keys ``0.*`` (norm) and ``2.*`` (conv), as
    the ``nn.Sequential`` it replaced."""

    def __init__(self, channels: int, cout: int = 1):
        super().__init__(
            nn.GroupNorm(groups_for(channels), channels), nn.SiLU(), nn.Conv3d(channels, cout, 3, padding=1)
        )


class SliceEncoder(nn.Module):
    """2D CNN: slice (B, 1, R, R) -> feature maps at ``map_size`` and a ``vector_dim`` vector.

    Stride-2 convolutions halve the map until ``map_size``; the vector comes from a further
    pooled projection. Returns (vector (B, vector_dim), map (B, C, map_size, map_size)).
    """

    def __init__(
        self, resolution: int, width: int = 16, max_width: int = 128, map_size: int = 8, vector_dim: int = 512
    ):
        super().__init__()
        if resolution < map_size or resolution % map_size:
            raise ValueError(f"resolution {resolution}: expected a multiple of map_size {map_size}")
        n_down = int(round(math.log2(resolution // map_size)))
        layers: list[nn.Module] = [nn.Conv2d(1, width, 3, padding=1), nn.SiLU()]
        c = width
        for _ in range(n_down):
            c2 = min(max_width, c * 2)
            layers += [nn.Conv2d(c, c2, 4, stride=2, padding=1), nn.GroupNorm(groups_for(c2), c2), nn.SiLU()]
            c = c2
        self.features = nn.Sequential(*layers)
        self.channels = c
        self.vector = nn.Sequential(nn.AdaptiveAvgPool2d(4), nn.Flatten(), nn.Linear(16 * c, vector_dim))

    def forward(self, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        m = self.features(s - 1.0)  # fields are ~1 in the freestream: encode the departure from it
        return self.vector(m), m


def maybe_checkpoint(enabled: bool, fn, *args):
    """``fn(*args)``, its activations recomputed in backward instead of kept when ``enabled`` and
    gradients are being recorded (activation checkpointing: memory for time, the same maths)."""
    if enabled and torch.is_grad_enabled():
        from torch.utils.checkpoint import checkpoint

        return checkpoint(fn, *args, use_reentrant=False)
    return fn(*args)


def n_upsamplings(resolution: int, start: int = 4) -> int:
    n = math.log2(resolution / start)
    if resolution % start or abs(n - round(n)) > 1e-9 or n < 1:
        raise ValueError(f"resolution: expected {start} x a power of two (e.g. 32, 64, 128), got {resolution}")
    return int(round(n))
