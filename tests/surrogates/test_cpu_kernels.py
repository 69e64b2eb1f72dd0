"""One switch for the CPU inference kernels, and the proof that they compute the models: every
shipped generator's field with the kernels equals its plain-torch field within 1e-4 m/s."""

from pathlib import Path

import numpy as np
import pytest
import torch

from surrogates import cpu_kernels
from surrogates.cpu_kernels import ENV, cpu_kernels as kernels, enabled, process_setting

CK = Path(__file__).resolve().parents[2] / "checkpoints"
TOL = 1e-4  # m/s


def test_the_switch_reads_the_variable_and_the_block_wins(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    assert enabled()
    for off in ("0", "false", "OFF", " no "):
        monkeypatch.setenv(ENV, off)
        assert not enabled(), off
    monkeypatch.setenv(ENV, "1")
    with kernels(False):
        assert not enabled()
        with kernels(True):
            assert enabled()
        assert not enabled()
    assert enabled()


def test_process_setting_restores_the_variable(monkeypatch):
    monkeypatch.setenv(ENV, "1")
    with process_setting(False):
        assert not enabled() and cpu_kernels.os.environ[ENV] == "0"
    assert cpu_kernels.os.environ[ENV] == "1"
    monkeypatch.delenv(ENV)
    with process_setting(False):
        pass
    assert ENV not in cpu_kernels.os.environ
    with pytest.raises(ValueError, match="expected true or false"):
        with process_setting("no"):
            pass


def _fields(volume: str, resolution: int, conditions=((2.0, 5.0), (4.0, 45.0))):
    from surrogates.inference.pipeline import SurrogatePipeline

    pipe = SurrogatePipeline(CK / "slice2d" / "model.ckpt", CK / volume, allow_extrapolation=True)
    out = {}
    for on in (True, False):
        with kernels(on):
            out[on] = [pipe.predict(s, a, resolution).velocity for s, a in conditions]
    return out


def _assert_same(out, name):
    for fast, plain in zip(out[True], out[False]):
        assert np.isfinite(fast).all() and np.isfinite(plain).all()
        diff = float(np.abs(fast.astype(np.float64) - plain).max())
        assert diff <= TOL, f"{name}: kernels and plain torch differ by {diff:.3g} m/s"


@pytest.mark.parametrize("volume", ["patchgan/model.ckpt", "gan2d3d_sa/model.ckpt", "patchgan_warmup/seed0.ckpt"])
def test_shipped_64_generators_equal_their_plain_torch_fields(volume):
    _assert_same(_fields(volume, 64), volume)


@pytest.mark.slow  # the grown 128^3 generator in plain torch: tens of seconds on 2 cores
def test_grown_128_generator_equals_its_plain_torch_field():
    _assert_same(_fields("patchgan_grown/model.ckpt", 128), "patchgan_grown")


def test_the_switch_reaches_every_kernel(monkeypatch):
    from surrogates.cpu_kernels import attention, channels_last

    x = torch.zeros(1, 8, 8, 8, 8)
    w = torch.zeros(8, 8, 3, 3, 3)
    q = torch.zeros(1, 4, 16, 8)
    with torch.no_grad():
        assert channels_last.takes_channels_last(x, w) == torch.backends.mkldnn.is_available()
        assert attention.takes_numba_attention(q)
        with kernels(False):
            assert not channels_last.takes_channels_last(x, w)
            assert not channels_last.block_takes_channels_last(x, w)
            assert not attention.takes_numba_attention(q)


def test_ssim_is_the_same_with_and_without_the_kernels():
    from surrogates.metrics import ssim_map

    g = torch.Generator().manual_seed(0)
    x = 1 + 0.05 * torch.randn(1, 1, 24, 24, 24, generator=g)
    y = x + 0.02 * torch.randn(1, 1, 24, 24, 24, generator=g)
    with torch.no_grad():
        fast = ssim_map(x, y)
        with kernels(False):
            plain = ssim_map(x, y)
    assert float((fast - plain).abs().max()) < 1e-5


def test_plain_torch_rows_get_their_own_cache_keys():
    from evaluation.score.sources import CheckpointSource

    args = ("p", str(CK / "slice2d" / "model.ckpt"), str(CK / "patchgan" / "model.ckpt"))
    fast = CheckpointSource(*args).fingerprint
    with kernels(False):
        plain = CheckpointSource(*args).fingerprint
    assert plain == fast + "-plain-torch"


def test_installed_kernels_survive_a_deep_copy_and_leave_the_state_dict_alone():
    import copy

    from surrogates.cpu_kernels.install import install_cpu_kernels
    from surrogates.networks.blocks import OutputHead, UpBlock

    torch.manual_seed(0)
    plain = torch.nn.Sequential(UpBlock(8, 8, dims=3, embed_dim=None), OutputHead(8))
    keys = list(plain.state_dict())
    fast = install_cpu_kernels(copy.deepcopy(plain))
    assert list(fast.state_dict()) == keys and "forward" not in vars(plain[0])
    twin = copy.deepcopy(fast)  # the weight average is a deep copy
    assert twin[0].forward.__self__ is twin[0] and twin[1].forward.__self__ is twin[1]
    x = torch.randn(1, 8, 8, 8, 8)
    with torch.no_grad():
        a, b, c = plain(x), fast(x), twin(x)
    assert torch.equal(b, c) and float((a - b).abs().max()) < 1e-4
