"""Float32 CPU inference of the 3D generators' blocks in the channels-last layout.

:func:`surrogates.cpu_kernels.install.conv3d_forward` runs oneDNN in the channels-last layout, but alone it
converts every input to that layout and every output back, because ATen's channels-last
GroupNorm loses precision (below). At 64^3 the shipped PatchGAN spent a fifth of its prediction
in those copies (cProfile, 2-core AMD EPYC, one thread). Here a whole upsampling block, or an
output head, stays channels-last from its input to its output:

* convolutions take oneDNN directly, channels-last in and out (:func:`conv_channels_last`);
* GroupNorm's statistics come from one numba pass over the channels-last volume, accumulated in
  float64 about a per-channel shift (:func:`group_norm_coefficients`), and the normalisation,
  its affine parameters and a FiLM modulation are folded into one per-channel scale and shift
  applied by ``torch.addcmul``.

* a convolution to one channel (the generators' last layer) runs as a numba row kernel on the
  channels-first volume (:func:`conv3_to_one`): oneDNN pads its one output channel to eight, so
  it cost as much as an 8 -> 8 convolution (8 -> 1 channels, one thread, with two training runs
  on the machine: 5.5 ms against 25 ms at 64^3, 36 ms against 174 ms at 128^3);
* a x2 trilinear resize writes straight into channels-last memory
  (:func:`surrogates.cpu_kernels.upsampling.upsample2_channels_last`).

``python benchmarks/prediction.py`` times the shipped generators before and after, paired.

Precision, against float64, on a GroupNorm input of mean 80 and standard deviation 3 (the scale
of the shipped PatchGAN's last activations): ATen's channels-first kernel 3.8e-6, its
channels-last kernel 4.7e-2, this one float32 rounding (tested in tests/surrogates/test_conv.py). Only
inference takes this path (:func:`takes_channels_last`): with a gradient, under autocast, or
off the CPU the modules' plain forward runs, unchanged.
"""

from __future__ import annotations

import contextlib

import numpy as np
import torch
import torch.nn.functional as F
from numba import njit
from torch import nn

from . import enabled

CHANNELS_LAST = torch.channels_last_3d
_DIRECT = [True]
_BLOCKS = [True]


@contextlib.contextmanager
def switched_off(flag: list):
    """Within this block ``flag[-1]`` is False: an inference path's switch (a stack, so that
    the blocks nest), turned off for the before/after timings of the path it replaced."""
    flag.append(False)
    try:
        yield
    finally:
        flag.pop()


def aten_dispatch():
    """Within this block every 3D convolution is left to ATen's own choice of kernel and the
    blocks run their plain forward (the path before either change, for before/after timings)."""
    return switched_off(_DIRECT)


def per_convolution_layout():
    """Within this block the blocks run their plain forward again, each convolution converting
    to channels-last and back (the path before this module), for before/after timings."""
    return switched_off(_BLOCKS)


def takes_channels_last(x: torch.Tensor, weight: torch.Tensor) -> bool:
    """Whether inference on ``x`` with a convolution of ``weight`` runs channels-last on oneDNN:
    float32 on a CPU, 5-D, no gradient and no autocast (whose casts happen in ``conv3d``'s
    dispatch, which a direct call would bypass), and not inside ``conv.aten_dispatch()``."""
    return (
        _DIRECT[-1]
        and enabled()
        and x.device.type == "cpu"
        and x.dtype == torch.float32
        and weight.dtype == torch.float32
        and x.dim() == 5
        and not torch.is_grad_enabled()
        and not torch.is_autocast_enabled("cpu")
        and torch.backends.mkldnn.is_available()
        and torch.backends.mkldnn.enabled
    )


def block_takes_channels_last(x: torch.Tensor, weight: torch.Tensor) -> bool:
    """:func:`takes_channels_last`, and not inside :func:`per_convolution_layout`."""
    return _BLOCKS[-1] and takes_channels_last(x, weight)


def conv_channels_last(conv: nn.Conv3d, x: torch.Tensor) -> torch.Tensor:
    """``conv(x)`` on oneDNN, (B, C, D, H, W) in any layout -> (B, C', D', H', W') channels-last.
    Zero padding only (the generators' convolutions)."""
    if conv.padding_mode != "zeros" or isinstance(conv.padding, str):
        raise ValueError(
            f"conv_channels_last: padding {conv.padding!r} / {conv.padding_mode!r}: expected integer zero padding"
        )
    return torch.ops.aten.mkldnn_convolution(
        x.contiguous(memory_format=CHANNELS_LAST),
        conv.weight.contiguous(memory_format=CHANNELS_LAST),
        conv.bias,
        list(conv.padding),
        list(conv.stride),
        list(conv.dilation),
        conv.groups,
    )


@njit(cache=True)
def _channel_moments(x):
    """Per-(sample, channel) mean and variance of x (B, N, C) float32, N voxels, C channels
    contiguous. Float64 sums of the departure from each channel's first value, so that a large
    mean does not cancel the variance."""
    B, N, C = x.shape
    mean = np.empty((B, C))
    var = np.empty((B, C))
    s = np.empty(C)
    q = np.empty(C)
    k = np.empty(C)
    for b in range(B):
        for c in range(C):
            s[c] = 0.0
            q[c] = 0.0
            k[c] = x[b, 0, c]
        for n in range(N):
            for c in range(C):
                d = np.float64(x[b, n, c]) - k[c]
                s[c] += d
                q[c] += d * d
        for c in range(C):
            m = s[c] / N
            mean[b, c] = k[c] + m
            var[b, c] = max(q[c] / N - m * m, 0.0)
    return mean, var


def group_norm_coefficients(x: torch.Tensor, norm: nn.GroupNorm) -> tuple[torch.Tensor, torch.Tensor]:
    """(scale, shift), each (B, C) float64, with ``norm(x) == x * scale + shift`` per channel.
    x: (B, C, D, H, W) float32 on the CPU, channels-last."""
    B, C = x.shape[:2]
    G = norm.num_groups
    if not x.is_contiguous(memory_format=CHANNELS_LAST):
        raise ValueError(f"group_norm_coefficients: input of strides {x.stride()}: expected channels-last")
    mean_c, var_c = _channel_moments(x.permute(0, 2, 3, 4, 1).reshape(B, -1, C).numpy())
    # every channel of a group covers the same voxels: the group's moments are the channels' averaged
    mean_c, var_c = mean_c.reshape(B, G, C // G), var_c.reshape(B, G, C // G)
    mean_g = mean_c.mean(axis=2, keepdims=True)
    var_g = (var_c + (mean_c - mean_g) ** 2).mean(axis=2, keepdims=True)
    rstd = torch.from_numpy(1.0 / np.sqrt(var_g + norm.eps))
    mean_g = torch.from_numpy(mean_g)
    w = (
        norm.weight.detach().double().view(1, G, C // G)
        if norm.affine
        else torch.ones(1, G, C // G, dtype=torch.float64)
    )
    b = (
        norm.bias.detach().double().view(1, G, C // G)
        if norm.affine
        else torch.zeros(1, G, C // G, dtype=torch.float64)
    )
    scale = w * rstd
    return scale.reshape(B, C), (b - mean_g * scale).reshape(B, C)


def scale_shift(x: torch.Tensor, scale: torch.Tensor, shift: torch.Tensor) -> torch.Tensor:
    """x * scale + shift per (sample, channel); x (B, C, D, H, W) channels-last, scale and shift
    (B, C); channels-last out. Applied to the (B, voxels, C) view: the same ``addcmul``
    broadcast over the 5-D tensor took 3.8x as long (5.4 against 1.4 ms at 8 x 64^3, one thread)."""
    B, C, D, H, W = x.shape
    flat = x.permute(0, 2, 3, 4, 1).reshape(B, -1, C)
    out = torch.addcmul(shift.to(x.dtype).view(B, 1, C), flat, scale.to(x.dtype).view(B, 1, C))
    return out.view(B, D, H, W, C).permute(0, 4, 1, 2, 3)


def group_norm_channels_last(x: torch.Tensor, norm: nn.GroupNorm) -> torch.Tensor:
    """``norm(x)`` for a channels-last float32 x, channels-last out, statistics in float64."""
    return scale_shift(x, *group_norm_coefficients(x, norm))


class ChannelsLastSequential(nn.Sequential):
    """``nn.Sequential`` (its state-dict keys) that runs on this module's kernels in float32 CPU
    inference when its layers are all 3D convolutions, GroupNorms and SiLUs, and returns
    channels-first; otherwise the plain ``nn.Sequential``. (B, C, D, H, W) in and out.

    A convolution to one channel (:func:`is_conv3_to_one`) runs :func:`conv3_to_one` on the
    channels-first volume; the others run channels-last on oneDNN. A GroupNorm takes the layout
    it is given: ATen's kernel channels-first, :func:`group_norm_channels_last` channels-last."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return channels_last_sequential_forward(self, x)


def channels_last_sequential_forward(self: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """The forward of :class:`ChannelsLastSequential`, for any ``nn.Sequential`` (the generators'
    output heads take it through ``install_cpu_kernels``)."""
    conv = next((m for m in self if isinstance(m, nn.Conv3d)), None)
    known = all(isinstance(m, (nn.Conv3d, nn.GroupNorm, nn.SiLU)) for m in self)
    if conv is None or not known or not block_takes_channels_last(x, conv.weight):
        return nn.Sequential.forward(self, x)
    for m in self:
        if is_conv3_to_one(m):
            x = conv3_to_one(m, x)
        elif isinstance(m, nn.Conv3d):
            x = conv_channels_last(m, x)
        elif isinstance(m, nn.GroupNorm):
            x = group_norm_channels_last(x, m) if not x.is_contiguous() else m(x)
        else:
            x = F.silu(x, inplace=True)
    return x.contiguous()


@njit(cache=True)
def _conv3_to_one(x, w, bias, out):
    """3x3x3 convolution, zero padding 1, of x (B, C, D, H, W) float32 channels-first to one
    channel, out (B, D, H, W): each output row is accumulated from the 9 x C input rows around it,
    one contiguous multiply-add pass per (channel, tap), in float32 (the accumulator oneDNN uses)."""
    B, C, D, H, W = x.shape
    acc = np.empty(W, np.float32)
    for b in range(B):
        for z in range(D):
            for y in range(H):
                for i in range(W):
                    acc[i] = bias
                for c in range(C):
                    for dz in range(3):
                        zz = z + dz - 1
                        if zz < 0 or zz >= D:
                            continue
                        for dy in range(3):
                            yy = y + dy - 1
                            if yy < 0 or yy >= H:
                                continue
                            row = x[b, c, zz, yy]
                            w0 = w[c, dz, dy, 0]
                            w1 = w[c, dz, dy, 1]
                            w2 = w[c, dz, dy, 2]
                            acc[0] += w1 * row[0] + w2 * row[1]
                            for i in range(1, W - 1):
                                acc[i] += w0 * row[i - 1] + w1 * row[i] + w2 * row[i + 1]
                            acc[W - 1] += w0 * row[W - 2] + w1 * row[W - 1]
                for i in range(W):
                    out[b, z, y, i] = acc[i]


def is_conv3_to_one(conv: nn.Module) -> bool:
    """Whether ``conv`` is a 3x3x3, stride-1, zero-padding-1 convolution to one channel (a
    generator's last layer): oneDNN pads its one output channel to 8 and does 8x the work."""
    return (
        isinstance(conv, nn.Conv3d)
        and conv.out_channels == 1
        and conv.groups == 1
        and tuple(conv.kernel_size) == (3, 3, 3)
        and tuple(conv.stride) == (1, 1, 1)
        and tuple(conv.dilation) == (1, 1, 1)
        and conv.padding_mode == "zeros"
        and tuple(conv.padding) == (1, 1, 1)
    )


def conv3_to_one(conv: nn.Conv3d, x: torch.Tensor) -> torch.Tensor:
    """``conv(x)`` for an :func:`is_conv3_to_one` convolution: (B, C, D, H, W) float32 on the CPU,
    any layout -> (B, 1, D, H, W)."""
    B, C, D, H, W = x.shape
    out = np.empty((B, D, H, W), np.float32)
    bias = float(conv.bias.detach()[0]) if conv.bias is not None else 0.0
    _conv3_to_one(x.detach().contiguous().numpy(), conv.weight.detach()[0].contiguous().numpy(), np.float32(bias), out)
    return torch.from_numpy(out)[:, None]
