"""The 3D convolution kernel (surrogates.cpu_kernels.install.conv3d_forward): oneDNN, channels-last,
in CPU inference once installed; nothing else changed."""

from pathlib import Path

import pytest
import torch
from torch import nn
from torch.profiler import profile

from surrogates.cpu_kernels.channels_last import aten_dispatch
from surrogates.cpu_kernels.install import install_cpu_kernels

ROOT = Path(__file__).resolve().parents[2]


def _pair(cin, cout, k, **kw):
    torch.manual_seed(0)
    ref = nn.Conv3d(cin, cout, k, **kw)
    ours = install_cpu_kernels(nn.Conv3d(cin, cout, k, **kw))
    ours.load_state_dict(ref.state_dict())  # the same keys
    return ref, ours


def _kernels(fn) -> set[str]:
    with profile() as prof:
        fn()
    return {e.key for e in prof.key_averages()}


@pytest.mark.parametrize("batch", [1, 3])
@pytest.mark.parametrize(
    "cin,cout,k,kw,r",
    [
        (16, 8, 3, {"padding": 1}, 32),
        (8, 1, 3, {"padding": 1}, 24),
        (5, 16, 4, {"stride": 2, "padding": 1}, 32),
        (16, 8, 1, {}, 16),
    ],
)
def test_inference_matches_nn_conv3d_and_avoids_the_reference_kernel(cin, cout, k, kw, r, batch):
    ref, ours = _pair(cin, cout, k, **kw)
    x = torch.randn(batch, cin, r, r, r)
    with torch.no_grad():
        want = nn.functional.conv3d(x.double(), ref.weight.double(), ref.bias.double(), **kw)
        got = ours(x)
        assert got.dtype == torch.float32 and got.is_contiguous()
        assert torch.allclose(got.double(), want, atol=1e-4, rtol=1e-5)
        names = _kernels(lambda: ours(x))
        assert "aten::mkldnn_convolution" in names and "aten::slow_conv3d_forward" not in names


def test_aten_dispatch_restores_atens_choice():
    ref, ours = _pair(16, 8, 3, padding=1)
    x = torch.randn(1, 16, 32, 32, 32)  # 1 x 16 x 32 x 32 = 16384 < 20480: ATen's reference kernel
    with torch.no_grad(), aten_dispatch():
        assert "aten::slow_conv3d_forward" in _kernels(lambda: ours(x))
    with torch.no_grad():
        assert "aten::slow_conv3d_forward" not in _kernels(lambda: ours(x))
        assert "aten::slow_conv3d_forward" in _kernels(lambda: ref(x))  # the plain module: ATen's choice


def test_training_and_autocast_keep_atens_path():
    ref, ours = _pair(8, 8, 3, padding=1)
    x = torch.randn(1, 8, 16, 16, 16, requires_grad=True)
    x2 = x.detach().clone().requires_grad_(True)
    ref(x).square().sum().backward()
    ours(x2).square().sum().backward()
    assert torch.equal(x.grad, x2.grad) and torch.equal(ref.weight.grad, ours.weight.grad)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        assert ours(x.detach()).dtype == torch.bfloat16  # autocast still casts


def test_shipped_generator_prediction_unchanged():
    from surrogates.inference.pipeline import SurrogatePipeline

    pipe = SurrogatePipeline(
        ROOT / "checkpoints" / "slice2d" / "model.ckpt", ROOT / "checkpoints" / "patchgan" / "model.ckpt"
    )
    with aten_dispatch():
        before, _ = pipe.predict_many(2.0, 30.0)
    after, _ = pipe.predict_many(2.0, 30.0)
    assert abs(after - before).max() < 1e-4  # m/s; the field is ~2 m/s
