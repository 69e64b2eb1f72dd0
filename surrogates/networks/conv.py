"""A 3D convolution that takes oneDNN, in the channels-last layout, for inference on a CPU.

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
channels-first layout: the channels-last GroupNorm kernel that would read it next sums in a way
that lost precision (shipped PatchGAN at 64^3: its last GroupNorm off by 1.6e-2 at values of 86,
the predicted field by 6e-3 m/s, against 1.2e-5 m/s channels-first; both against float64).
The generators' upsampling blocks and output heads skip those copies: they stay channels-last
from input to output with their own float64 GroupNorm statistics
(:mod:`surrogates.cpu_kernels.channels_last`).
Larger batches, which ATen sends to oneDNN channels-first, gain too: the shipped PatchGAN's 3D
generator per condition, batch 1 / 3 / 5, 0.079 / 0.109 / 0.132 s with only batches of one
taken directly, 0.077 / 0.076 / 0.116 s with every batch (ensemble members and latents are
predicted in one call). Only inference takes the direct call: with a gradient (training) ATen's
dispatch is kept. :func:`aten_dispatch` turns the direct call off, for before/after timings.
"""

from __future__ import annotations

from torch import nn

from ..cpu_kernels.channels_last import aten_dispatch, conv_channels_last, takes_channels_last

__all__ = ["Conv3d", "aten_dispatch"]


class Conv3d(nn.Conv3d):
    """``nn.Conv3d`` with the same parameters and state-dict keys. In float32 inference on a
    CPU it runs on oneDNN in the channels-last layout and returns channels-first (module
    docstring). (B, C, D, H, W) in and out."""

    def _conv_forward(self, input, weight, bias):
        if self.padding_mode == "zeros" and not isinstance(self.padding, str) and takes_channels_last(input, weight):
            return conv_channels_last(self, input).contiguous()
        return super()._conv_forward(input, weight, bias)
