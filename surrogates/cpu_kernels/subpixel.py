"""A 3x3x3 convolution of a nearest-neighbour x2 upsampled volume, computed at the low resolution.

The upsampling blocks enlarge their input by repeating each voxel 2x2x2 and convolve the result
(:class:`~surrogates.networks.blocks.UpBlock`). Along one axis, output 2i reads the upsampled
voxels 2i-1, 2i, 2i+1, which are the input's i-1, i, i: its three taps (w0, w1, w2) act as two,
(w0, w1 + w2), on input i-1 and i; output 2i+1 reads i, i, i+1, so (w0 + w1, w2) on i and i+1.
In 3D each of the 8 parities of an output voxel is a 2x2x2 convolution of the input with folded
weights. All 8 run as one oneDNN convolution of the input to 8 x C' channels (kernel 2, padding
1: 8/27 of the multiply-adds), and a numba pass interleaves them into the x2 volume.

At 64^3 for the shipped PatchGAN's last block (8 -> 8 channels, one thread, 2-core AMD EPYC,
idle): 14.0 ms for upsample and convolution, against 4.3 ms for the folded convolution plus the
interleave (``python benchmarks/prediction.py`` times the generators with and without it). The
sums of weights round differently: within 1e-6 relative of the plain path (tested in
tests/surrogates/test_channels_last.py). Only the channels-last inference path uses it.
"""

from __future__ import annotations

import torch
from numba import njit
from torch import nn

from .channels_last import CHANNELS_LAST, switched_off

_ON = [True]
# per axis and output parity: which of the three taps fall on each of the two input voxels
_FOLD = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]], [[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]], dtype=torch.float64)


def upsample_then_convolve():
    """Within this block the blocks upsample and then convolve at the high resolution (the path
    before this module, for before/after timings)."""
    return switched_off(_ON)


def folds(conv: nn.Conv3d) -> bool:
    """Whether ``conv`` can take :func:`conv_of_upsampled`: 3x3x3, padding 1, stride 1, no
    dilation or groups, zero padding, and not inside :func:`upsample_then_convolve`."""
    return (
        _ON[-1]
        and isinstance(conv, nn.Conv3d)
        and tuple(conv.kernel_size) == (3, 3, 3)
        and tuple(conv.padding) == (1, 1, 1)
        and tuple(conv.stride) == (1, 1, 1)
        and tuple(conv.dilation) == (1, 1, 1)
        and conv.groups == 1
        and conv.padding_mode == "zeros"
    )


def folded_weights(conv: nn.Conv3d) -> tuple[torch.Tensor, torch.Tensor | None]:
    """(weight (8 C', C, 2, 2, 2) channels-last, bias (8 C',) or None), folded in float64 and kept
    on the module until its weights change. Output channel ((a x 2 + b) x 2 + c) x C' + o is
    channel o of the output voxels of parity (a, b, c)."""
    w = conv.weight
    key = (w.data_ptr(), w._version, None if conv.bias is None else (conv.bias.data_ptr(), conv.bias._version))
    hit = getattr(conv, "_subpixel_cache", None)
    if hit is not None and hit[0] == key:
        return hit[1], hit[2]
    cout, cin = w.shape[:2]
    w2 = torch.einsum("apx,bqy,crz,oixyz->abcoipqr", _FOLD, _FOLD, _FOLD, w.detach().double())
    w2 = w2.reshape(8 * cout, cin, 2, 2, 2).to(w.dtype).contiguous(memory_format=CHANNELS_LAST)
    b8 = conv.bias.detach().repeat(8) if conv.bias is not None else None
    conv._subpixel_cache = (key, w2, b8)
    return w2, b8


@njit(cache=True)
def _interleave(y, out):
    """out[b, 2i+a, 2j+p, 2k+c, o] = y[b, i+a, j+p, k+c, ((a x 2 + p) x 2 + c) x C' + o] for
    y (B, D+1, H+1, W+1, 8 C') and out (B, 2D, 2H, 2W, C'), both channels fastest."""
    B, D2, H2, W2, C = out.shape
    for b in range(B):
        for i2 in range(D2):
            a = i2 & 1
            i = (i2 >> 1) + a
            for j2 in range(H2):
                p = j2 & 1
                j = (j2 >> 1) + p
                for k2 in range(W2):
                    c = k2 & 1
                    base = ((a * 2 + p) * 2 + c) * C
                    k = (k2 >> 1) + c
                    for o in range(C):
                        out[b, i2, j2, k2, o] = y[b, i, j, k, base + o]


def conv_of_upsampled(conv: nn.Conv3d, x: torch.Tensor) -> torch.Tensor:
    """``conv(F.interpolate(x, scale_factor=2, mode="nearest"))`` for a float32 CPU x (B, C, D,
    H, W) in any layout -> (B, C', 2D, 2H, 2W) channels-last (``conv``: :func:`folds`)."""
    w2, b8 = folded_weights(conv)
    y = torch.ops.aten.mkldnn_convolution(
        x.contiguous(memory_format=CHANNELS_LAST), w2, b8, [1, 1, 1], [1, 1, 1], [1, 1, 1], 1
    )
    B, _, D, H, W = x.shape
    out = torch.empty(B, conv.out_channels, 2 * D, 2 * H, 2 * W, dtype=x.dtype, memory_format=CHANNELS_LAST)
    _interleave(y.permute(0, 2, 3, 4, 1).numpy(), out.permute(0, 2, 3, 4, 1).numpy())
    return out


@njit(cache=True)
def _add_upsampled(out, x):
    """out[b, i, j, k, c] += x[b, i // 2, j // 2, k // 2, c] for out (B, 2D, 2H, 2W, C) and x (B, D, H,
    W, C), channels fastest."""
    B, D2, H2, W2, C = out.shape
    for b in range(B):
        for i2 in range(D2):
            for j2 in range(H2):
                for k2 in range(W2):
                    src = x[b, i2 >> 1, j2 >> 1, k2 >> 1]
                    dst = out[b, i2, j2, k2]
                    for c in range(C):
                        dst[c] += src[c]


def add_upsampled_(out: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """``out += F.interpolate(x, scale_factor=2, mode="nearest")`` in place, without the upsampled
    volume: out (B, C, 2D, 2H, 2W) and x (B, C, D, H, W), both float32 channels-last on the CPU."""
    if not (out.is_contiguous(memory_format=CHANNELS_LAST) and x.is_contiguous(memory_format=CHANNELS_LAST)):
        raise ValueError("add_upsampled_: expected channels-last out and x")
    _add_upsampled(out.permute(0, 2, 3, 4, 1).numpy(), x.permute(0, 2, 3, 4, 1).numpy())
    return out
