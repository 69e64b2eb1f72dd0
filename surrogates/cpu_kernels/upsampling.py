"""x2 and arbitrary-size trilinear resizes for CPU inference, written straight into channels-last
memory (numba), switched like the other channels-last blocks (``channels_last.aten_dispatch``)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from numba import njit

from . import enabled
from .channels_last import _BLOCKS, _DIRECT


@njit(cache=True)
def _upsample2_into(x, out, c0):
    """Trilinear x2 resize, align_corners=False, of x (B, C, D, H, W) float32 into channels
    c0..c0+C of out (B, 2D, 2H, 2W, C_out). Along each axis output 2i reads 0.25 x[i-1] + 0.75
    x[i] and 2i+1 reads 0.75 x[i] + 0.25 x[i+1], indices clamped at the edges: torch's source
    coordinates for an exact factor of 2, whose weights are exact in binary."""
    B, C, D, H, W = x.shape
    row = np.empty(W, np.float32)
    for b in range(B):
        for od in range(2 * D):
            d0, d1, wd1 = _taps(od, D)
            for oh in range(2 * H):
                h0, h1, wh1 = _taps(oh, H)
                w00 = (1 - wd1) * (1 - wh1)
                w01 = (1 - wd1) * wh1
                w10 = wd1 * (1 - wh1)
                w11 = wd1 * wh1
                for c in range(C):
                    for i in range(W):
                        row[i] = (
                            w00 * x[b, c, d0, h0, i]
                            + w01 * x[b, c, d0, h1, i]
                            + w10 * x[b, c, d1, h0, i]
                            + w11 * x[b, c, d1, h1, i]
                        )
                    for i in range(W):
                        lo = row[i - 1] if i > 0 else row[0]
                        hi = row[i + 1] if i < W - 1 else row[W - 1]
                        out[b, od, oh, 2 * i, c0 + c] = np.float32(0.25) * lo + np.float32(0.75) * row[i]
                        out[b, od, oh, 2 * i + 1, c0 + c] = np.float32(0.75) * row[i] + np.float32(0.25) * hi


@njit(cache=True, inline="always")
def _taps(o, n):
    """Source indices and the second one's weight for output index o of an axis of n inputs."""
    i = o // 2
    if o % 2 == 0:
        if i == 0:
            return 0, 0, np.float32(0.0)
        return i - 1, i, np.float32(0.75)
    return i, min(i + 1, n - 1), np.float32(0.25)


def upsample2_channels_last(parts: list[torch.Tensor], append: torch.Tensor | None = None) -> torch.Tensor:
    """``torch.cat([F.interpolate(p, scale_factor=2, mode="trilinear") for p in parts] + [append], 1)``
    written straight into one channels-last tensor (no concatenation, no layout copy): parts
    (B, C_k, D, H, W) float32 on the CPU, append (B, C', 2D, 2H, 2W) or None -> (B, C, 2D, 2H, 2W)
    channels-last. One pass per output row: 36 ms for 8 + 1 channels at 64^3 -> 128^3 on one
    thread here, against 320 ms for torch's trilinear kernel and the concatenation."""
    B, _, D, H, W = parts[0].shape
    C = sum(p.shape[1] for p in parts) + (0 if append is None else append.shape[1])
    out = np.empty((B, 2 * D, 2 * H, 2 * W, C), np.float32)
    c0 = 0
    for p in parts:
        if p.shape[0] != B or tuple(p.shape[2:]) != (D, H, W):
            raise ValueError(
                f"upsample2_channels_last: part of shape {tuple(p.shape)}: expected ({B}, C, {D}, {H}, {W})"
            )
        _upsample2_into(p.detach().float().contiguous().numpy(), out, c0)
        c0 += p.shape[1]
    result = torch.from_numpy(out).permute(0, 4, 1, 2, 3)
    if append is not None:
        if tuple(append.shape[2:]) != (2 * D, 2 * H, 2 * W) or append.shape[0] != B:
            raise ValueError(
                f"upsample2_channels_last: append of shape {tuple(append.shape)}: expected ({B}, "
                f"C, {2 * D}, {2 * H}, {2 * W})"
            )
        result[:, c0:].copy_(append)
    return result


def resize_trilinear(x: torch.Tensor, size: int) -> torch.Tensor:
    """``F.interpolate(x, size=(size,) * 3, mode="trilinear", align_corners=False)`` for x
    (B, C, r, r, r), channels-first out; an exact x2 in float32 CPU inference takes
    :func:`upsample2_channels_last` (1.6 ms against 25 ms for one channel at 128^3 here)."""
    if (
        size == 2 * x.shape[-1]
        and x.shape[-3] == x.shape[-2] == x.shape[-1]
        and _BLOCKS[-1]
        and _DIRECT[-1]
        and enabled()
        and x.device.type == "cpu"
        and x.dtype == torch.float32
        and not torch.is_autocast_enabled("cpu")
        and not (torch.is_grad_enabled() and x.requires_grad)
    ):
        return upsample2_channels_last([x]).contiguous()
    return F.interpolate(x, size=(size,) * 3, mode="trilinear", align_corners=False)
