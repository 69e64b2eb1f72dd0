"""surrogates.cpu_kernels.channels_last: whole blocks channels-last in float32 CPU inference, the
same maths as their plain forward (float64 reference), and nothing else changed."""

from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn
from torch.profiler import profile

from surrogates.networks.blocks import OutputHead, UpBlock
from surrogates.cpu_kernels.channels_last import (
    CHANNELS_LAST,
    ChannelsLastSequential,
    group_norm_channels_last,
    group_norm_coefficients,
    per_convolution_layout,
)
from surrogates.cpu_kernels.channels_last import aten_dispatch
from surrogates.cpu_kernels.install import install_cpu_kernels

Conv3d = nn.Conv3d

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("channels,groups", [(8, 8), (16, 8), (9, 3)])
def test_group_norm_statistics_hold_a_large_mean(channels, groups):
    # the scale of the shipped PatchGAN's last activations: mean ~80, sd ~3
    torch.manual_seed(0)
    x = torch.randn(2, channels, 24, 20, 16) * 3 + 80 + torch.arange(channels).view(1, -1, 1, 1, 1)
    norm = nn.GroupNorm(groups, channels)
    with torch.no_grad():
        norm.weight.uniform_(0.5, 2.0)
        norm.bias.uniform_(-1.0, 1.0)
        want = nn.functional.group_norm(x.double(), groups, norm.weight.double(), norm.bias.double(), norm.eps)
        xc = x.contiguous(memory_format=CHANNELS_LAST)
        got = group_norm_channels_last(xc, norm)
        scale, shift = group_norm_coefficients(xc, norm)
    assert got.is_contiguous(memory_format=CHANNELS_LAST) and got.dtype == torch.float32
    assert (got.double() - want).abs().max() < 2e-5
    assert scale.dtype == torch.float64 and scale.shape == (2, channels) and shift.shape == (2, channels)


def test_group_norm_statistics_want_channels_last():
    with pytest.raises(ValueError, match="channels-last"):
        group_norm_coefficients(torch.randn(1, 8, 4, 4, 4), nn.GroupNorm(8, 8))


def _ref(module, *args):
    """The module's plain forward in float64 (which never takes the channels-last path)."""
    m = module.double()
    try:
        with torch.no_grad():
            return m(*(a.double() if a is not None else None for a in args))
    finally:
        module.float()


@pytest.mark.parametrize("cin,cout,film", [(16, 8, True), (8, 8, False), (32, 16, True)])
def test_upblock_inference_matches_its_plain_forward(cin, cout, film):
    torch.manual_seed(1)
    blk = install_cpu_kernels(UpBlock(cin, cout, dims=3, embed_dim=12 if film else None).eval())
    if film:
        nn.init.normal_(blk.film.proj.weight, std=0.3)  # a FiLM that modulates, not the zero init
    with torch.no_grad():
        for p in (blk.norm1.weight, blk.norm2.weight):
            p.uniform_(0.5, 1.5)
    x, e = torch.randn(2, cin, 10, 12, 8) * 2 + 3, torch.randn(2, 12)
    want = _ref(blk, x, e if film else None)
    with torch.no_grad():
        got = blk(x, e if film else None)
        with aten_dispatch():
            plain = blk(x, e if film else None)
    assert got.shape == (2, cout, 20, 24, 16) and got.is_contiguous()  # channels-first to callers
    with torch.no_grad(), profile() as prof:
        blk(x, e if film else None)
    ran = {ev.key for ev in prof.key_averages()}
    assert "aten::mkldnn_convolution" in ran and "aten::native_group_norm" not in ran  # the channels-last path ran
    with torch.no_grad(), per_convolution_layout(), profile() as prof:
        before = blk(x, e if film else None)
    assert "aten::native_group_norm" in {ev.key for ev in prof.key_averages()}  # the path before, for timings
    assert (before.double() - want).abs().max() < 2e-5 * max(1.0, want.abs().max().item())
    assert (got.double() - want).abs().max() < 2e-5 * max(1.0, want.abs().max().item())
    assert (plain.double() - want).abs().max() < 2e-5 * max(1.0, want.abs().max().item())


def test_sequential_head_matches_and_falls_back():
    torch.manual_seed(2)
    head = install_cpu_kernels(
        ChannelsLastSequential(Conv3d(9, 8, 3, padding=1), nn.GroupNorm(4, 8), nn.SiLU(), Conv3d(8, 1, 3, padding=1))
    )
    x = torch.randn(1, 9, 16, 16, 16) * 4 + 60
    want = _ref(head, x)
    with torch.no_grad():
        got = head(x)
    assert got.is_contiguous() and (got.double() - want).abs().max() < 1e-4
    out = install_cpu_kernels(OutputHead(8))
    assert set(out.state_dict()) == {"0.weight", "0.bias", "2.weight", "2.bias"}  # the old Sequential's keys
    y = torch.randn(1, 8, 12, 12, 12)
    with torch.no_grad():
        assert (out(y).double() - _ref(out, y)).abs().max() < 1e-5
    # a layer it does not know: the plain Sequential runs, the same result
    odd = ChannelsLastSequential(Conv3d(4, 4, 3, padding=1), nn.ReLU())
    z = torch.randn(1, 4, 8, 8, 8)
    with torch.no_grad():
        assert torch.allclose(
            odd(z), torch.relu(nn.functional.conv3d(z, odd[0].weight, odd[0].bias, padding=1)), atol=1e-5
        )


def test_training_keeps_the_plain_path():
    torch.manual_seed(3)
    blk = install_cpu_kernels(UpBlock(8, 8, dims=3, embed_dim=4))
    x = torch.randn(1, 8, 6, 6, 6, requires_grad=True)
    out = blk(x, torch.randn(1, 4))
    out.square().sum().backward()
    assert x.grad is not None and out.is_contiguous()
    e = torch.randn(1, 4)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        got = blk(x.detach(), e)
        with aten_dispatch():
            plain = blk(x.detach(), e)
    assert torch.equal(got, plain)  # autocast: the plain path, its casts included


@pytest.mark.slow
def test_grown_generator_prediction_unchanged():
    from surrogates.inference.pipeline import SurrogatePipeline

    pipe = SurrogatePipeline(
        ROOT / "checkpoints" / "slice2d" / "model.ckpt", ROOT / "checkpoints" / "patchgan_grown" / "model.ckpt"
    )
    with aten_dispatch():
        before, _ = pipe.predict_many(2.0, 30.0)
    after, _ = pipe.predict_many(2.0, 30.0)
    assert before.shape[-3:] == (128, 128, 128) and np.abs(after - before).max() < 1e-4  # m/s


@pytest.mark.parametrize("shape", [(1, 8, 12, 12, 12), (2, 1, 7, 7, 7)])
def test_x2_resize_matches_torch_trilinear(shape):
    from surrogates.cpu_kernels.upsampling import resize_trilinear, upsample2_channels_last

    torch.manual_seed(4)
    x = torch.randn(*shape) * 5 + 2
    size = 2 * shape[-1]
    want = nn.functional.interpolate(x.double(), size=(size,) * 3, mode="trilinear", align_corners=False)
    with torch.no_grad():
        got = resize_trilinear(x, size)
    assert got.is_contiguous() and got.shape == want.shape and (got.double() - want).abs().max() < 1e-5
    extra = torch.randn(shape[0], 1, size, size, size)
    both = upsample2_channels_last([x, x + 1], append=extra)
    assert both.is_contiguous(memory_format=CHANNELS_LAST) and both.shape[1] == 2 * shape[1] + 1
    assert (both[:, : shape[1]].double() - want).abs().max() < 1e-5
    assert (both[:, shape[1] : 2 * shape[1]].double() - want - 1).abs().max() < 1e-5
    assert torch.equal(both[:, -1:], extra)
    with pytest.raises(ValueError, match="expected"):
        upsample2_channels_last([x, torch.randn(shape[0], 1, 3, 3, 3)])
    # a gradient, or a factor other than 2: torch's own kernel, which autograd follows
    xg = x.clone().requires_grad_(True)
    resize_trilinear(xg, size).sum().backward()
    assert xg.grad is not None
    odd = resize_trilinear(x, size + 1)
    assert torch.allclose(
        odd, nn.functional.interpolate(x, size=(size + 1,) * 3, mode="trilinear", align_corners=False)
    )


@pytest.mark.parametrize(
    "batch,cin,shape,bias", [(1, 8, (16, 16, 16), True), (2, 9, (7, 12, 5), False), (1, 1, (4, 3, 2), True)]
)
def test_convolution_to_one_channel_matches_conv3d(batch, cin, shape, bias):
    from surrogates.cpu_kernels.channels_last import conv3_to_one, is_conv3_to_one

    torch.manual_seed(5)
    conv = Conv3d(cin, 1, 3, padding=1, bias=bias)
    assert (
        is_conv3_to_one(conv)
        and not is_conv3_to_one(Conv3d(cin, 2, 3, padding=1))
        and not is_conv3_to_one(Conv3d(cin, 1, 3, padding=0))
    )
    x = torch.randn(batch, cin, *shape) * 3 + 10
    want = nn.functional.conv3d(
        x.double(), conv.weight.double(), None if conv.bias is None else conv.bias.double(), padding=1
    )
    with torch.no_grad():
        for layout in (torch.contiguous_format, CHANNELS_LAST):
            got = conv3_to_one(conv, x.contiguous(memory_format=layout))
            assert got.shape == want.shape and got.dtype == torch.float32
            assert (got.double() - want).abs().max() < 1e-4 * want.abs().max().item()


@pytest.mark.parametrize("heads,width,queries,keys", [(4, 4, 4096, 512), (2, 8, 300, 77), (1, 3, 5, 1)])
def test_narrow_head_attention_matches_float64(heads, width, queries, keys):
    """The numba attention against float64 softmax attention, with scores up to about 30 apart
    (exponentials down to e^-30) and as close as ATen's kernel is."""
    import torch.nn.functional as F

    from surrogates.cpu_kernels.attention import attention

    g = torch.Generator().manual_seed(heads * 100 + width)
    q = torch.randn(2, heads, queries, width, generator=g) * 3
    k = torch.randn(2, heads, keys, width, generator=g)
    v = torch.randn(2, heads, keys, width, generator=g)
    exact = F.scaled_dot_product_attention(q.double(), k.double(), v.double())
    aten = F.scaled_dot_product_attention(q, k, v)
    got = attention(q, k, v)
    assert got.shape == aten.shape and got.dtype == torch.float32
    err, aten_err = float((got.double() - exact).abs().max()), float((aten.double() - exact).abs().max())
    assert err < 1e-5 and err <= 2 * aten_err + 1e-7


def test_cross_attention_takes_numba_only_in_float32_inference():
    from surrogates.cpu_kernels.attention import sdpa_attention, takes_numba_attention
    from surrogates.networks.blocks import CrossAttention

    torch.manual_seed(0)
    att = install_cpu_kernels(CrossAttention(16, 32, heads=4))
    nn.init.normal_(att.out.weight)  # zero-initialised: the attention would not show
    x, tokens = torch.randn(1, 16, 8, 8, 8), torch.randn(1, 40, 32)
    with torch.no_grad():
        assert takes_numba_attention(torch.zeros(1, 4, 2, 4))
        with profile() as prof:
            got = att(x, tokens)
        assert not any("scaled_dot_product" in e.name for e in prof.events())
        with sdpa_attention():
            assert not takes_numba_attention(torch.zeros(1, 4, 2, 4))
            plain = att(x, tokens)
        assert not takes_numba_attention(torch.zeros(1, 4, 2, 4, dtype=torch.float64))
        assert not takes_numba_attention(torch.zeros(1, 4, 2, 32))  # wide heads: ATen's kernel
    assert (got - plain).abs().max() < 1e-5
    assert not takes_numba_attention(torch.zeros(1, 4, 2, 4))  # a gradient is recorded here
    out = att(x.requires_grad_(True), tokens)
    out.sum().backward()
    assert x.grad is not None


@pytest.mark.parametrize(
    "batch,cin,cout,shape,bias", [(1, 8, 8, (9, 9, 9), True), (2, 16, 8, (5, 7, 6), False), (1, 3, 5, (1, 2, 3), True)]
)
def test_convolution_of_upsampled_volume_matches_float64(batch, cin, cout, shape, bias):
    """The folded low-resolution convolution against conv3d of the upsampled volume in float64,
    edges included; a changed weight is folded again."""
    import torch.nn.functional as F

    from surrogates.cpu_kernels.subpixel import conv_of_upsampled, folds, upsample_then_convolve

    torch.manual_seed(batch + cin)
    conv = nn.Conv3d(cin, cout, 3, padding=1, bias=bias)
    x = torch.randn(batch, cin, *shape) * 2 + 1
    with torch.no_grad():
        want = F.conv3d(
            F.interpolate(x.double(), scale_factor=2, mode="nearest"),
            conv.weight.double(),
            None if conv.bias is None else conv.bias.double(),
            padding=1,
        )
        got = conv_of_upsampled(conv, x)
        assert got.shape == want.shape and got.is_contiguous(memory_format=CHANNELS_LAST)
        assert (got.double() - want).abs().max() < 1e-5 * max(1.0, want.abs().max().item())
        conv.weight.mul_(-2.0)
        again = conv_of_upsampled(conv, x)
        assert (
            again.double() + 2 * want - (0 if conv.bias is None else 3 * conv.bias.double().view(1, -1, 1, 1, 1))
        ).abs().max() < 1e-4 * max(1.0, want.abs().max().item())
    assert folds(conv)
    with upsample_then_convolve():
        assert not folds(conv)
    assert not folds(nn.Conv3d(cin, cout, 3, padding=2, dilation=2)) and not folds(nn.Conv3d(cin, cout, 1))


def test_adding_an_upsampled_volume_in_place_matches_torch():
    import torch.nn.functional as F

    from surrogates.cpu_kernels.subpixel import add_upsampled_

    torch.manual_seed(4)
    x = torch.randn(2, 5, 3, 4, 2).contiguous(memory_format=CHANNELS_LAST)
    out = torch.randn(2, 5, 6, 8, 4).contiguous(memory_format=CHANNELS_LAST)
    want = out + F.interpolate(x, scale_factor=2, mode="nearest")
    assert add_upsampled_(out, x) is out and torch.equal(out, want)
    with pytest.raises(ValueError, match="channels-last"):
        add_upsampled_(out.contiguous(), x)
