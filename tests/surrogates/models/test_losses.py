import numpy as np
import pytest
import torch
from torchmetrics.functional.image import structural_similarity_index_measure as tm_ssim

from surrogates.models import losses as L
from surrogates import metrics as M


def test_hinge_signs():
    good_real, good_fake = torch.full((4,), 2.0), torch.full((4,), -2.0)
    assert L.hinge_d(good_real, good_fake) == 0  # confident, correct D: no loss
    assert L.hinge_d(-good_real, -good_fake) == pytest.approx(6.0)
    assert L.hinge_g(torch.tensor([3.0, 1.0])) == pytest.approx(-2.0)  # G gains when D calls fakes real


def test_r1_on_known_gradient():
    # D(x) = sum(a * x^2) per sample -> grad = 2 a x, ||grad||^2 = sum 4 a^2 x^2
    a = torch.tensor([0.5, -1.5, 2.0])
    x = torch.tensor([[1.0, 2.0, 3.0], [0.0, -1.0, 1.0]], requires_grad=True)
    logits = (a * x * x).sum(1)
    expected = ((2 * a * x.detach()) ** 2).sum(1).mean()
    assert float(L.r1_penalty(x, logits)) == pytest.approx(float(expected))


def test_gmse_weight_map():
    t = torch.ones(2, 1, 16, 16, 16)
    t[:, :, 8:, :, :] = 0.5  # a step along x
    w = L.gmse_weights(t, sigma=1.0, gamma=0.5)
    assert w.shape == t.shape
    assert torch.allclose(w.flatten(1).mean(1), torch.ones(2), atol=1e-5)
    step = w[0, 0, 7:9].mean()
    flat = w[0, 0, 0:3].mean()
    assert step > 10 * flat  # weight concentrates on the high-gradient region
    # an extra region multiplies the weight there
    extra = torch.zeros_like(t)
    extra[..., :, :8, :] = 1
    w2 = L.gmse_weights(t, 1.0, 0.5, extra, 3.0)
    assert w2[0, 0, 7:9, :8].mean() / w2[0, 0, 7:9, 8:].mean() == pytest.approx(4.0, rel=1e-4)
    p = t + 0.1
    assert L.gmse(p, t, w) == pytest.approx(0.01, rel=1e-5)  # uniform error: weights average to 1


@pytest.mark.parametrize("dims", [2, 3])
def test_ssim_matches_torchmetrics(dims, rng):
    shape = (2, 1) + (24,) * dims
    base = torch.from_numpy(rng.random(shape).astype(np.float32))
    x = torch.nn.functional.avg_pool3d(base, 3, 1, 1) if dims == 3 else torch.nn.functional.avg_pool2d(base, 3, 1, 1)
    y = (x + 0.05 * torch.from_numpy(rng.standard_normal(shape).astype(np.float32))).clamp(0, 1)
    ours = M.ssim(x, y, data_range=1.0)
    ref = tm_ssim(x, y, data_range=1.0)
    assert float(ours) == pytest.approx(float(ref), abs=1e-3)
    assert float(M.ssim(x, x)) == pytest.approx(1.0, abs=1e-6)


def test_ssim_loss_backward():
    x = torch.rand(1, 1, 16, 16, 16, requires_grad=True)
    L.ssim_loss(x, torch.rand(1, 1, 16, 16, 16)).backward()
    assert torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_perceptual_off_without_weights(tmp_path):
    with pytest.warns(UserWarning, match="VGG-19 weights not found"):
        p = L.PerceptualSliceLoss(weights_path=str(tmp_path / "none.pth"))
    assert not p.active
    assert p(torch.rand(1, 1, 8, 8, 8), torch.rand(1, 1, 8, 8, 8)) == 0


def test_perceptual_with_local_weights(tmp_path):
    from torchvision.models import vgg19

    path = tmp_path / "vgg19.pth"
    torch.save(vgg19().state_dict(), path)  # random weights stand in for the real file
    p = L.PerceptualSliceLoss(weights_path=str(path), layers=(3,))
    assert p.active
    x = torch.rand(1, 1, 16, 16, 16)
    assert p(x, x) == 0 and p(x, torch.rand_like(x)) > 0


def test_wake_masks():
    m = L.wake_masks(torch.tensor([0.0, 40.0]), 32, 10.0)
    assert m.shape == (2, 1, 32, 32, 32)
    assert 0 < m.mean() < 0.2
    assert not torch.equal(m[0], m[1])
    m2 = L.wake_masks(torch.tensor([0.0]), 32, 10.0, dims=2)
    assert m2.shape == (1, 2, 32, 32)


def test_r1_uses_the_hinge_reduction_of_a_patch_map():
    # a map of 4^3 patch logits, each = sum(x) / 64 of a sample: the mean logit's input gradient
    # is 1/64 per element, so R1 = n_elements / 64^2 per sample (the sum would give 1 per element)
    x = torch.randn(2, 1, 4, 4, 4, requires_grad=True)
    logits = x.sum(dim=(1, 2, 3, 4), keepdim=True).expand(2, 1, 4, 4, 4) / 64
    assert float(L.r1_penalty(x, logits)) == pytest.approx(64 / 64**2, rel=1e-6)


def test_discriminator_stats():
    gap, acc = L.discriminator_stats(torch.tensor([1.0, 3.0, -1.0, 2.0]), torch.tensor([-1.0, -1.0, 1.0, -3.0]))
    assert float(gap) == pytest.approx(1.25 - (-1.0))
    assert float(acc) == pytest.approx(0.75)


def _wake_like_pair(rng, n=32):
    """A smooth field near 1 (v / U) with a wake-like dip, and the same + 2 % noise."""
    z, y, x = np.meshgrid(*(np.linspace(-1, 1, n),) * 3, indexing="ij")
    truth = 1.0 - 0.3 * np.exp(-((y**2 + z**2) / 0.05)) * (x > -0.5)
    noisy = truth + 0.02 * rng.standard_normal(truth.shape)
    t = torch.from_numpy(truth.astype(np.float32))[None, None]
    return torch.from_numpy(noisy.astype(np.float32))[None, None], t


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float16])
def test_ssim_loss_and_logged_metric_are_fp32_inside_autocast(dtype, rng):
    from hydra.utils import instantiate

    from tests.hydra_utils import compose_cfg

    pred, truth = _wake_like_pair(rng)
    ref_loss = float(M.ssim(pred, truth))
    ref_metric = float(tm_ssim(pred, truth, data_range=1.0))
    with torch.autocast("cpu", dtype=dtype):
        got_loss = float(M.ssim(pred, truth))
        unguarded = float(tm_ssim(pred, truth, data_range=1.0))
    assert got_loss == pytest.approx(ref_loss, abs=1e-4)
    # torchmetrics' own filters drift far past 1e-4 under autocast: what the module must guard
    assert abs(unguarded - ref_metric) > 1e-3

    # the logged val/ssim: the module's validation step under autocast, generator output fixed
    module = instantiate(compose_cfg(overrides=["model=patchgan", "data.resolution=32"]).model)
    module.generate = lambda batch, z=None, net=None: pred.to(dtype)
    module.target = lambda batch: truth
    batch = {"speed": torch.tensor([2.0]), "angle": torch.tensor([20.0])}
    with torch.autocast("cpu", dtype=dtype):
        module.validation_step(batch, 1)
    got_metric = float(module.val_metrics.compute()["val/ssim"])
    ref_bf = float(tm_ssim(pred.to(dtype).float(), truth, data_range=1.0))  # the prediction's own rounding
    assert got_metric == pytest.approx(ref_bf, abs=1e-4)


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float16])
def test_gmse_weights_are_fp32_inside_autocast(dtype, rng):
    _, truth = _wake_like_pair(rng)
    ref = L.gmse_weights(truth, 1.0, 0.5)
    with torch.autocast("cpu", dtype=dtype):
        got = L.gmse_weights(truth, 1.0, 0.5)
    assert got.dtype == torch.float32
    assert torch.allclose(got, ref, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("dims", [2, 3])
def test_separable_filter_matches_dense_convolution_and_its_gradient(dims):
    x = torch.rand((2, 3) + (9,) * dims, dtype=torch.float64, requires_grad=True)
    k = M.gaussian_kernel1d(1.5, 2, dtype=torch.float64)
    dense = k
    for _ in range(dims - 1):
        dense = dense[..., None] * k
    conv = torch.nn.functional.conv3d if dims == 3 else torch.nn.functional.conv2d
    padded = torch.nn.functional.pad(x.reshape(6, 1, *x.shape[2:]), [2, 2] * dims, mode="reflect")
    ref = conv(padded, dense[None, None]).reshape(x.shape)
    assert torch.allclose(M.separable_filter(x, k), ref, atol=1e-12)
    assert torch.autograd.gradcheck(lambda t: M.separable_filter(t, k), (x,))


def test_cpu_forward_filter_equals_the_autograd_path():
    """Without a gradient on a CPU, 3D fp32 filtering takes the fused numba passes
    (surrogates.cpu_kernels.separable): the same numbers as the in-place torch path, edges included
    (axes of 6 to 19 samples, an 11-tap window reflected at both ends)."""
    from surrogates.cpu_kernels.separable import filter3d

    torch.manual_seed(0)
    x = torch.rand(2, 3, 6, 13, 19)
    k = M.gaussian_kernel1d(1.5, 5, dtype=torch.float64)
    torch_path = M.separable_filter(x.clone().requires_grad_(True), k).detach()
    with torch.no_grad():
        fast = M.separable_filter(x, k)
    assert torch.allclose(fast, torch_path, atol=1e-6, rtol=0)
    assert not torch.equal(fast, x)
    # the whole SSIM map: moments inside the first pass, the formula in one pass at the end
    p, t = 1 + 0.1 * torch.rand(2, 1, 12, 7, 16), 1 + 0.1 * torch.rand(2, 1, 12, 7, 16)
    with torch.enable_grad():
        ref = M.ssim_map(p.clone().requires_grad_(True), t).detach()
    with torch.no_grad():
        got = M.ssim_map(p, t)
    assert got.shape == ref.shape and torch.allclose(got, ref, atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="longer than 5"):
        filter3d(np.zeros((1, 5, 8, 8), np.float32), k.numpy())


def test_ssim_matches_torchmetrics_in_float64_and_stays_within_1e4_in_fp32(rng):
    """Fields of v / U sit near 1: the moments about the mean keep fp32 at the float64 value,
    where torchmetrics' own fp32 3D SSIM cancels to an error above 1e-3."""
    pred, truth = _wake_like_pair(rng, 40)
    exact = float(tm_ssim(pred.double(), truth.double(), data_range=1.0))
    assert float(M.ssim(pred.double(), truth.double())) == pytest.approx(exact, abs=1e-9)
    assert float(M.ssim(pred, truth)) == pytest.approx(exact, abs=1e-4)
    m = M.ssim_map(pred, truth)
    _, ref_map = tm_ssim(pred.double(), truth.double(), data_range=1.0, return_full_image=True)
    assert torch.allclose(m.double(), ref_map, atol=1e-4)


def test_wake_masks_on_device_equal_the_region_rule():
    from surrogates.data.regions import wake_region_mask

    angles = torch.tensor([0.0, 12.5, 25.0, 50.0, -30.0])
    m = L.wake_masks(angles, 32, 10.0)
    for i, a in enumerate(angles.tolist()):
        assert torch.equal(m[i, 0].bool(), torch.from_numpy(wake_region_mask(32, a, 10.0)))


def test_under_weight_counts_too_slow_voxels_more():
    from surrogates.models import losses as Lf

    t = torch.ones(1, 1, 4, 4, 4)
    slow, fast = t - 0.1, t + 0.1
    assert torch.allclose(Lf.mse(slow, t, under_weight=3.0), 4 * Lf.mse(slow, t))
    assert torch.allclose(Lf.mse(fast, t, under_weight=3.0), Lf.mse(fast, t))
    w = Lf.gmse_weights(t + torch.linspace(0, 1, 64).view(1, 1, 4, 4, 4))
    assert torch.allclose(Lf.gmse(slow, t, w, under_weight=3.0), 4 * Lf.gmse(slow, t, w))
    half = torch.where(torch.arange(64).view(1, 1, 4, 4, 4) < 32, slow, fast).requires_grad_(True)
    Lf.mse(half, t, under_weight=3.0).backward()
    g = half.grad.flatten()
    assert torch.allclose(g[:32], 4 * -g[32:])  # the too-slow half pulls four times harder
    assert torch.allclose(Lf.mse(fast, t, over_weight=2.0), 3 * Lf.mse(fast, t))
    assert torch.allclose(Lf.mse(slow, t, over_weight=2.0), Lf.mse(slow, t))


def _thin_wake(batch: int = 2, n: int = 24) -> torch.Tensor:
    """v / U volumes: free stream 1, a solid block (v = 0), and a thin slow line (the wake)."""
    t = torch.ones(batch, 1, n, n, n)
    t[:, :, 4:8, 10:14, 10:14] = 0.0  # solid
    t[:, :, 8:, 11:13, 11:13] = 0.9  # the wake, 2 x 2 voxels wide
    t[1, :, 8:, 10:14, 10:14] = 0.95  # the second sample's wake is wider
    return t


def test_shear_layer_mask_is_the_departure_from_the_free_stream_without_the_solid():
    t = _thin_wake()
    m = L.shear_layer_mask(t, 0.02)
    assert m.dtype == torch.bool and m.shape == t.shape
    assert not m[:, :, 4:8, 10:14, 10:14].any()  # solid voxels are not shear layer
    assert m[0].sum() == 16 * 4 and m[1].sum() == 16 * 16
    assert not L.shear_layer_mask(t, 0.2).any()  # a 10 % deficit is below a 20 % threshold


def test_shear_share_puts_exactly_the_share_on_the_shear_layer_and_keeps_the_mean():
    t = _thin_wake()
    plain = L.gmse_weights(t, 1.0, 0.5)
    m = L.shear_layer_mask(t, 0.02).float()
    before = (plain * m).flatten(1).sum(1) / plain.flatten(1).sum(1)
    assert (before < 0.5).all()  # the thin wake holds little of the plain map's weight
    w = L.gmse_weights(t, 1.0, 0.5, shear_share=0.5)
    share = (w * m).flatten(1).sum(1) / w.flatten(1).sum(1)
    assert torch.allclose(share, torch.full_like(share, 0.5), atol=1e-5)
    assert torch.allclose(w.flatten(1).mean(1), torch.ones(2), atol=1e-5)
    # the weights' ranking inside and outside the region is kept (one factor each)
    inside = m[0] > 0
    ratio = w[0][inside] / plain[0][inside]
    assert torch.allclose(ratio, ratio[0].expand_as(ratio), rtol=1e-4)


def test_shear_share_leaves_a_sample_already_above_it_or_without_a_shear_layer_unchanged():
    t = _thin_wake()
    w = torch.rand_like(t) + 0.5
    region = L.shear_layer_mask(t, 0.02)
    out = L.with_shear_share(w, region, 1e-4)  # both samples already hold more than 0.01 %
    assert torch.equal(out, w)
    empty = torch.zeros_like(region)
    assert torch.equal(L.with_shear_share(w, empty, 0.5), w)
    with pytest.raises(ValueError, match="shear_share"):
        L.with_shear_share(w, region, 1.0)


def test_shear_share_option_is_checked_by_name():
    from surrogates.models.gan_options import check_options

    assert check_options({"shear_share": 0.5}, None, None, False, 1.0, 4)["shear_threshold"] == 0.02
    for bad in ({"shear_share": 1.0}, {"shear_share": -0.1}, {"shear_threshold": 0.0}):
        with pytest.raises(ValueError, match="model.loss.shear"):
            check_options(bad, None, None, False, 1.0, 4)
