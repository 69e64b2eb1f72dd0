"""The shipped checkpoints: weights only, safe to load, each rebuilding its model, with a card."""

from pathlib import Path

import pytest
import torch

from surrogates.checkpoints import load_module, read_checkpoint

ROOT = Path(__file__).resolve().parents[1] / "checkpoints"
SHIPPED = sorted(ROOT.glob("*/model.ckpt"))
EXPECTED = {"slice2d", "patchgan", "gan2d3d_sa", "fid_encoder", "current_nn", "cfd_nn"}


def test_every_model_is_shipped_under_100_mb():
    assert {p.parent.name for p in SHIPPED} == EXPECTED
    assert sum(p.stat().st_size for p in SHIPPED) < 100e6


@pytest.mark.parametrize("ckpt", SHIPPED, ids=lambda p: p.parent.name)
def test_shipped_checkpoint_is_weights_only_and_rebuilds(ckpt):
    raw = read_checkpoint(ckpt)  # weights_only=True
    assert "optimizer_states" not in raw and "loops" not in raw
    m = load_module(ckpt)
    assert (ckpt.parent / "MODEL_CARD.md").read_text().startswith("# Model card")
    name = ckpt.parent.name
    with torch.no_grad():
        if name == "slice2d":
            out = m.inference_generator()(torch.tensor([2.0]), torch.tensor([20.0]))
            assert out.shape[:2] == (1, 2)
        elif name in ("patchgan", "gan2d3d_sa"):
            R = m.hparams.resolution
            s = torch.ones(1, 1, R, R)
            assert m.inference_generator()(s, s, torch.tensor([2.0]), torch.tensor([20.0])).shape == (1, 1, R, R, R)
        elif name == "fid_encoder":
            R = m.hparams.resolution
            assert m.encoder(torch.ones(2, 1, R, R, R)).shape == (2, m.hparams.num_features)
        else:
            out = m(torch.tensor([2.0]), torch.tensor([20.0]), torch.tensor([[76.0, 0.0, 0.0]]), torch.tensor([[-4.0, 0.0, -2.0]]))
            assert out.shape == (1, 130, 3)
            assert torch.allclose(out[0, 0], torch.tensor([76.0, 0.0, 0.0]))
