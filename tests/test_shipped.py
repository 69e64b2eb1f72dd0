"""The shipped checkpoints: weights only, safe to load, each rebuilding its model, with a card."""

from pathlib import Path

import pytest
import torch

from surrogates.checkpoints import load_module, read_checkpoint

ROOT = Path(__file__).resolve().parents[1] / "checkpoints"
SHIPPED = sorted(ROOT.glob("*/*.ckpt"))  # model.ckpt per model, plus any candidate beside it
EXPECTED = {"slice2d", "patchgan", "gan2d3d_sa", "fid_encoder", "current_nn", "cfd_nn"}


def test_every_model_is_shipped_under_100_mb():
    assert {p.parent.name for p in SHIPPED if p.name == "model.ckpt"} == EXPECTED
    assert sum(p.stat().st_size for p in SHIPPED) < 100e6


@pytest.mark.parametrize("ckpt", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_checkpoint_is_weights_only_and_rebuilds(ckpt):
    raw = read_checkpoint(ckpt)  # weights_only=True
    assert "optimizer_states" not in raw and "loops" not in raw
    m = load_module(ckpt)
    from surrogates.model_card import card_name

    card = (ckpt.parent / card_name(ckpt)).read_text()
    assert card.startswith("# Model card")
    if ckpt.name != "model.ckpt":
        assert f"file `{ckpt.name}`" in card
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


def test_card_of_a_mid_run_checkpoint_quotes_its_own_epoch(tiny_checkpoints, tmp_path):
    """A checkpoint picked from epoch 0 of a longer run is described by epoch 0's validation row,
    not by the run's last one."""
    from surrogates.checkpoints import export_checkpoint

    metrics = tmp_path / "metrics.csv"
    metrics.write_text("epoch,step,train/g,val/mse,val/psnr,val/ssim\n0,9,1.0,,,\n0,9,,0.0123,19.1,0.51\n1,19,,0.0045,23.5,0.77\n")
    _, card_path = export_checkpoint(Path(tiny_checkpoints["patchgan"]), tmp_path / "ship" / "model.ckpt", metrics)
    card = card_path.read_text()
    assert read_checkpoint(tmp_path / "ship" / "model.ckpt")["epoch"] == 0
    assert "## Validation at epoch 0" in card
    section = card.split("## Validation at epoch 0")[1].split("Curve")[0]
    assert "19.1" in section and "23.5" not in section
    assert "| 0 (this checkpoint) | 9 |" in card and "| 1 | 19 |" in card
