"""Warm start across resolutions (``init_from``): what fits is copied, the rest stays fresh."""

import pytest
import torch
from hydra.utils import instantiate

from surrogates.checkpoints.loading import CheckpointError, read_checkpoint
from surrogates.training.warm_start import warm_start
from tests.hydra_utils import compose_cfg


def _model(name, resolution):
    cfg = compose_cfg(overrides=[f"model={name}", f"data.resolution={resolution}"])
    torch.manual_seed(1)
    return instantiate(cfg.model)


def test_patchgan_32_to_64_copies_matching_tensors_from_the_average(tiny_checkpoints):
    src = read_checkpoint(tiny_checkpoints["patchgan"])["state_dict"]
    model = _model("patchgan", 64)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    result = warm_start(model, tiny_checkpoints["patchgan"])
    after = model.state_dict()
    assert result.from_average  # the shipped recipe averages the generator
    # the first upsampling block has the same shape at both resolutions: it comes from the
    # source's averaged generator, into the generator and its average alike
    k = "blocks.0.conv1.weight"
    assert torch.equal(after[f"generator.{k}"], src[f"ema.module.{k}"])
    assert torch.equal(after[f"ema.module.{k}"], src[f"ema.module.{k}"])
    assert not torch.equal(after[f"generator.{k}"], before[f"generator.{k}"])
    # the block 64^3 adds has no counterpart at 32^3: still its fresh initialisation
    new = "generator.blocks.3.conv1.weight"
    assert "ema.module.blocks.3.conv1.weight" not in src
    assert torch.equal(after[new], before[new])
    assert 0 < result.copied_parameters < result.total_parameters
    assert result.copied_tensors + result.fresh_tensors == len(after)
    # and the warm-started model runs at its own resolution
    with torch.no_grad():
        out = model.generator(
            torch.ones(1, 1, 64, 64),
            torch.ones(1, 1, 64, 64),
            torch.tensor([2.0]),
            torch.tensor([10.0]),
            torch.zeros(1, 128),
        )
    assert out.shape == (1, 1, 64, 64, 64) and torch.isfinite(out).all()


def test_another_architecture_is_refused_by_name(tiny_checkpoints):
    with pytest.raises(CheckpointError, match="given as init_from.*slice"):
        warm_start(_model("patchgan", 32), tiny_checkpoints["slice2d"])
    with pytest.raises(CheckpointError, match="init_from=.*Gan2D3DGenerator.*PatchGANGenerator"):
        warm_start(_model("patchgan", 32), tiny_checkpoints["gan2d3d_sa"])
