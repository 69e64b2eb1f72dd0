"""The grown generator (64 -> 128 progressive growing): it starts as its base resized, and only
its head learns unless the base is unfrozen."""

import torch
import torch.nn.functional as F
from hydra.utils import instantiate

from surrogates.checkpoints.loading import load_module
from surrogates.training.warm_start import warm_start
from tests.hydra_utils import compose_cfg


def _grown(base_resolution=32, extra=()):
    cfg = compose_cfg(
        overrides=[
            "model=patchgan_grown",
            f"data.resolution={2 * base_resolution}",
            f"model.generator.base_resolution={base_resolution}",
            *extra,
        ]
    )
    torch.manual_seed(3)
    return instantiate(cfg.model)


def _inputs(res, batch=2):
    g = torch.Generator().manual_seed(5)
    h = 1 + 0.2 * torch.rand(batch, 1, res, res, generator=g)
    v = 1 + 0.2 * torch.rand(batch, 1, res, res, generator=g)
    return h, v, torch.tensor([1.5, 3.0][:batch]), torch.tensor([10.0, 40.0][:batch]), torch.zeros(batch, 128)


def test_before_any_step_the_grown_model_is_its_warm_start_resized(tiny_checkpoints):
    model = _grown()
    result = warm_start(model, tiny_checkpoints["patchgan"])
    assert result.from_average and 0 < result.copied_parameters < result.total_parameters
    base = load_module(tiny_checkpoints["patchgan"]).inference_generator().eval()
    grown = model.inference_generator().eval()
    h, v, s, a, z = _inputs(32)
    with torch.no_grad():
        resized = F.interpolate(base(h, v, s, a, z), size=(64,) * 3, mode="trilinear", align_corners=False)
        out_half = grown(h, v, s, a, z)  # planes at the base resolution (the pipeline)
        # planes at the full resolution (training data) are area-averaged first: the nearest
        # upsampling of the same planes averages back to them exactly
        up = lambda x: F.interpolate(x, scale_factor=2, mode="nearest")  # noqa: E731
        out_full = grown(up(h), up(v), s, a, z)
    assert out_half.shape == (2, 1, 64, 64, 64)
    torch.testing.assert_close(out_half, resized, atol=1e-5, rtol=0)
    torch.testing.assert_close(out_full, resized, atol=1e-5, rtol=0)
    # and the base's own values differ from a fresh generator's: the copy took place
    fresh = _grown().generator
    with torch.no_grad():
        assert (fresh(h, v, s, a, z) - out_half).abs().max() > 1e-3


def test_a_frozen_base_gets_no_gradient_and_the_head_learns():
    model = _grown()
    gen = model.generator
    h, v, s, a, z = _inputs(64)
    target = 1 + 0.1 * torch.rand(2, 1, 64, 64, 64, generator=torch.Generator().manual_seed(2))
    opt = torch.optim.Adam([p for p in gen.parameters() if p.requires_grad], lr=1e-3)
    base_before = {k: p.clone() for k, p in gen.base.named_parameters()}
    losses = []
    for _ in range(8):
        opt.zero_grad()
        loss = F.mse_loss(gen(h, v, s, a, z), target)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert all(p.grad is None for p in gen.base.parameters())
    assert all(torch.equal(p, base_before[k]) for k, p in gen.base.named_parameters())
    assert losses[-1] < losses[0]
    # unfrozen, the base learns too
    unfrozen = _grown(extra=["model.generator.train_base=true"]).generator
    F.mse_loss(unfrozen(h, v, s, a, z), target).backward()
    assert unfrozen.base.widen.weight.grad is not None and unfrozen.base.widen.weight.grad.abs().sum() > 0


def test_a_base_of_the_wrong_size_is_refused():
    import pytest

    from surrogates.networks.grown import GrownPatchGANGenerator

    with pytest.raises(ValueError, match="resolution = 2 x base_resolution"):
        GrownPatchGANGenerator(resolution=64, base_resolution=16)


def test_the_masked_resize_keeps_the_solid_voxels_out_of_the_fluid_ones(tiny_checkpoints):
    """All fluid, it is the plain resize; with a solid voxel, the fluid voxels beside it keep the
    fluid field's values instead of being pulled towards the solid's zero; the mask is saved."""
    plain = _grown()
    masked = _grown(extra=["model.generator.masked_resize=true"])
    for m in (plain, masked):
        warm_start(m, tiny_checkpoints["patchgan"])
    gp, gm = plain.inference_generator().eval(), masked.inference_generator().eval()
    h, v, s, a, z = _inputs(32)
    with torch.no_grad():
        torch.testing.assert_close(gm(h, v, s, a, z), gp(h, v, s, a, z), atol=1e-5, rtol=0)
        solid = torch.zeros(64, 64, 64, dtype=torch.bool)
        solid[30, 30, 30] = True  # one R^3 voxel: its whole R/2 voxel (15, 15, 15) is solid
        for m in masked.modules():
            if hasattr(m, "set_solid"):
                m.set_solid(solid)
        assert gm.fluid[0, 0].sum() == 32**3 - 1 and gm.fluid[0, 0, 15, 15, 15] == 0
        # the base's field with its solid voxel at zero, as the base is trained to predict there
        base = gm.base
        coarse = 1 + base.out(base.features(h, v, s, a, z))
        coarse[:, :, 15, 15, 15] = 0.0
        fluid = gm.fluid
        up = lambda x: F.interpolate(x, size=(64,) * 3, mode="trilinear", align_corners=False)  # noqa: E731
        expect = up(coarse * fluid) / up(fluid)
        pulled = up(coarse)
    assert (expect[:, :, 29:33, 29:33, 29:33] - pulled[:, :, 29:33, 29:33, 29:33]).abs().max() > 0.05
    with torch.no_grad():
        out = gm(h, v, s, a, z)
    near = (slice(None), slice(None), slice(29, 33), slice(29, 33), slice(29, 33))
    torch.testing.assert_close(out[near], expect[near], atol=1e-5, rtol=0)
    # the mask travels with the weights
    again = _grown(extra=["model.generator.masked_resize=true"])
    again.load_state_dict(masked.state_dict())
    assert torch.equal(again.inference_generator().fluid, gm.fluid)
    import pytest

    with pytest.raises(ValueError, match=r"expected \(64, 64, 64\)"):
        gm.set_solid(torch.zeros(32, 32, 32, dtype=torch.bool))


def test_training_gives_the_masked_resize_the_dataset_solid_mask(small_dataset):
    """``train()``'s step before fitting: the generator and its averaged copy both get the
    training set's mask at the base resolution."""
    from surrogates.data import load_dataset
    from surrogates.networks.grown import base_fluid
    from surrogates.training.fit import give_solid_mask

    cfg = compose_cfg(
        overrides=[
            "model=patchgan_grown",
            "data.resolution=32",
            "model.generator.base_resolution=16",
            "model.generator.masked_resize=true",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
        ]
    )
    model, datamodule = instantiate(cfg.model), instantiate(cfg.data)
    give_solid_mask(model, datamodule)
    expect = base_fluid(load_dataset(small_dataset).solid)
    assert expect.shape == (1, 1, 16, 16, 16) and 0 < int((expect == 0).sum()) < 16**3
    assert torch.equal(model.generator.fluid, expect)
    assert torch.equal(model.inference_generator().fluid, expect)


def test_the_grown_2d3dgan_sa_starts_as_its_64_model_resized_and_its_base_learns(tiny_checkpoints):
    cfg = compose_cfg(
        overrides=[
            "model=gan2d3d_sa_grown",
            "data.resolution=64",
            "model.generator.base_resolution=32",
            "model.generator.train_base=true",
        ]
    )
    torch.manual_seed(3)
    model = instantiate(cfg.model)
    result = warm_start(model, tiny_checkpoints["gan2d3d_sa"])
    assert result.copied_parameters > 0.9 * sum(p.numel() for p in model.generator.base.parameters())
    base = load_module(tiny_checkpoints["gan2d3d_sa"]).inference_generator().eval()
    grown = model.inference_generator().eval()
    h, v, s, a, z = _inputs(32)
    with torch.no_grad():
        resized = F.interpolate(base(h, v, s, a, z), size=(64,) * 3, mode="trilinear", align_corners=False)
        torch.testing.assert_close(grown(h, v, s, a, z), resized, atol=1e-5, rtol=0)
    gen = model.generator.train()
    F.mse_loss(gen(h, v, s, a, z), torch.ones(2, 1, 64, 64, 64)).backward()
    assert gen.base.enc_h.parameters().__next__().grad is not None
    assert gen.head[-1].weight.grad.abs().sum() > 0  # the zero-initialised last layer learns first
