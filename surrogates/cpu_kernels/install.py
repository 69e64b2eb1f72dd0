"""Swap the CPU inference kernels into a built model: ``networks/`` stays plain torch, and
:func:`install_cpu_kernels` gives the modules that have a faster float32 CPU inference path a
forward that takes it when its gate allows (a CPU, float32, no gradient, no autocast, the switch
on: :func:`surrogates.cpu_kernels.enabled`) and runs the module's own forward otherwise.

The model's parameters, buffers and state-dict keys are untouched; only bound methods and
function attributes of the module instances change, so a deep copy (the weight average) keeps
them and a checkpoint holds none of them. Called once when a Lightning module is built, so the
pipeline, validation and evaluation all run the same way.
"""

from __future__ import annotations

import types

import torch
import torch.nn.functional as F
from torch import nn

from .attention import attention as numba_attention
from .attention import takes_numba_attention
from .channels_last import (
    CHANNELS_LAST,
    block_takes_channels_last,
    channels_last_sequential_forward,
    conv_channels_last,
    group_norm_channels_last,
    group_norm_coefficients,
    scale_shift,
    takes_channels_last,
)
from .subpixel import add_upsampled_, conv_of_upsampled, folds
from .upsampling import resize_trilinear, upsample2_channels_last


def conv3d_forward(self: nn.Conv3d, input, weight, bias):
    """``nn.Conv3d._conv_forward`` on oneDNN in the channels-last layout in inference on a CPU,
    channels-first out.

    Why a direct oneDNN call (measured when it was written):

    ATen chooses between oneDNN and its reference ``slow_conv3d`` with a rule written for images: a
    float32 batch of one goes to the reference kernel unless batch x channels x depth x height is over
    20480 (``ConvParams::use_mkldnn`` in ``aten/src/ATen/native/Convolution.cpp``). Prediction runs one
    condition at a time, so every volume at 32^3 and below of the generators took the slow kernel,
    and the 64^3 ones ran on oneDNN in the channels-first layout, half as fast as channels-last.
    Measured on this project's 2-core AMD EPYC (AVX2), 2 threads, 3x3x3 kernels, batch 1:

    | convolution | ATen's choice | oneDNN | oneDNN, channels-last |
    |---|---|---|---|
    | 16 -> 8 channels, 32^3 | 47.8 ms (reference) | 3.2 ms | 1.5 ms |
    | 8 -> 8 channels, 64^3 | 18.7 ms (oneDNN) | 16.2 ms | 7.4 ms |
    | 8 -> 1 channel, 64^3 | 16.8 ms (oneDNN) | 15.9 ms | 7.5 ms |

    Outputs agree to 1e-4 on values of order 10 (summation order). The output is copied back to the
    channels-first layout: the channels-last GroupNorm kernel that would read it next sums in a way that lost
    precision (shipped PatchGAN at 64^3: its last GroupNorm off by 1.6e-2 at values of 86, the predicted field
    by 6e-3 m/s, against 1.2e-5 m/s channels-first; both against float64). The generators' upsampling blocks
    and output heads skip those copies: they stay channels-last from input to output with their own float64
    GroupNorm statistics (:mod:`surrogates.cpu_kernels.channels_last`). Larger batches, which ATen sends to
    oneDNN channels-first, gain too: the shipped PatchGAN's 3D generator per condition, batch 1 / 3 / 5, 0.079
    / 0.109 / 0.132 s with only batches of one taken directly, 0.077 / 0.076 / 0.116 s with every batch
    (ensemble members and latents are predicted in one call). Only inference takes the direct call: with a
    gradient (training) ATen's dispatch is kept. :func:`surrogates.cpu_kernels.channels_last.aten_dispatch`
    turns the direct call off, for before/after timings.
    """
    if self.padding_mode == "zeros" and not isinstance(self.padding, str) and takes_channels_last(input, weight):
        return conv_channels_last(self, input).contiguous()
    return nn.Conv3d._conv_forward(self, input, weight, bias)


def attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Narrow-head attention on the numba kernel where it is faster, else torch's fused one."""
    return numba_attention(q, k, v) if takes_numba_attention(q) else F.scaled_dot_product_attention(q, k, v)


def upblock_forward(self, x: torch.Tensor, e: torch.Tensor | None = None) -> torch.Tensor:
    """``UpBlock.forward`` in float32 CPU inference, channels-last throughout; the second norm and
    FiLM fold into one per-channel scale and shift."""
    if not (self.dims == 3 and block_takes_channels_last(x, self.conv1.weight)):
        return type(self).forward(self, x, e)
    x = x.contiguous(memory_format=CHANNELS_LAST)
    # both paths from the upsampled volume run at the low resolution when they can: the first
    # convolution folded (subpixel), the 1x1 skip before the upsampling it commutes with
    low = folds(self.conv1)
    if low:
        h = conv_of_upsampled(self.conv1, x)
    else:
        x = F.interpolate(x, scale_factor=2, mode="nearest")
        h = conv_channels_last(self.conv1, x)
    h = F.silu(group_norm_channels_last(h, self.norm1), inplace=True)
    h = conv_channels_last(self.conv2, h)
    scale, shift = group_norm_coefficients(h, self.norm2)
    if self.film is not None:
        gamma, beta = (u.double() for u in self.film.proj(e).chunk(2, dim=1))
        scale, shift = scale * (1 + gamma), shift * (1 + gamma) + beta
    skip = x if isinstance(self.skip, nn.Identity) else conv_channels_last(self.skip, x)
    h = scale_shift(h, scale, shift)
    h = add_upsampled_(h, skip) if low else h.add_(skip)
    return F.silu(h, inplace=True).contiguous()


def grown_head_input(self, f: torch.Tensor, coarse_up: torch.Tensor) -> torch.Tensor:
    """The grown generator's head input, [up(f), up(coarse)], written channels-last directly."""
    if block_takes_channels_last(f, self.head[0].weight):  # f is at base_resolution = resolution / 2
        return upsample2_channels_last([f], append=coarse_up)
    return type(self).head_input(self, f, coarse_up)


def install_cpu_kernels(model: nn.Module) -> nn.Module:
    """Give every module of ``model`` that has a kernel its fast inference path (in place);
    returns ``model``. Calling it twice changes nothing more."""
    from ..networks.blocks import CrossAttention, OutputHead, UpBlock
    from ..networks.grown import GrownPatchGANGenerator

    for m in model.modules():
        if isinstance(m, nn.Conv3d):
            m._conv_forward = types.MethodType(conv3d_forward, m)
        elif isinstance(m, CrossAttention):
            m.attend = attend
        elif isinstance(m, UpBlock):
            m.forward = types.MethodType(upblock_forward, m)
        elif isinstance(m, OutputHead):
            m.forward = types.MethodType(channels_last_sequential_forward, m)
        elif isinstance(m, GrownPatchGANGenerator):
            m.resize = resize_trilinear
            m.head_input = types.MethodType(grown_head_input, m)
            m.head.forward = types.MethodType(channels_last_sequential_forward, m.head)
    return model
