"""The shipped checkpoints: weights only, safe to load, each rebuilding its model, with a card."""

from pathlib import Path

import pytest
import torch

from surrogates.checkpoints.loading import load_module, read_checkpoint

ROOT = Path(__file__).resolve().parents[1] / "checkpoints"
SHIPPED = sorted(ROOT.glob("*/*.ckpt"))  # model.ckpt per model, plus any candidate beside it
EXPECTED = {
    "slice2d",
    "slice2d_rans",
    "patchgan",
    "patchgan_grown",
    "patchgan_grown_rans",
    "gan2d3d_sa",
    "fid_encoder",
    "fid_encoder_rans",
    "current_nn",
    "cfd_nn",
    # trained on the v2 RANS truth (the propelled, layered case)
    "slice2d_rans_v2",
    "patchgan_grown_rans_v2",
    "gan2d3d_sa_rans_v2",
    "current_nn_rans",
    "cfd_nn_rans",
}


def test_every_model_is_shipped_under_110_mb():
    assert {p.parent.name for p in SHIPPED if p.name == "model.ckpt"} == EXPECTED
    # two RANS generations ship side by side (v1 for comparison, v2 the truth): 105 MB in all
    assert sum(p.stat().st_size for p in SHIPPED) < 110e6


@pytest.mark.parametrize("ckpt", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_checkpoint_is_weights_only_and_rebuilds(ckpt):
    raw = read_checkpoint(ckpt)  # weights_only=True
    assert "optimizer_states" not in raw and "loops" not in raw
    m = load_module(ckpt)
    from surrogates.checkpoints.card import card_name

    card = (ckpt.parent / card_name(ckpt)).read_text()
    assert card.startswith("# Model card")
    if ckpt.name != "model.ckpt":
        assert f"file `{ckpt.name}`" in card
    name = ckpt.parent.name
    with torch.no_grad():
        if name in ("slice2d", "slice2d_rans", "slice2d_rans_v2"):
            out = m.inference_generator()(torch.tensor([2.0]), torch.tensor([20.0]))
            assert out.shape[:2] == (1, 2)
        elif name in (
            "patchgan",
            "patchgan_grown",
            "patchgan_grown_rans",
            "patchgan_grown_rans_v2",
            "patchgan_warmup",
            "gan2d3d_sa",
            "gan2d3d_sa_rans_v2",
        ):
            R = m.hparams.resolution
            s = torch.ones(1, 1, R, R)
            out = m.inference_generator()(s, s, torch.tensor([2.0]), torch.tensor([20.0]))
            assert out.shape == (1, 1, R, R, R) and torch.isfinite(out).all()
        elif name in ("fid_encoder", "fid_encoder_rans"):
            R = m.hparams.resolution
            assert m.encoder(torch.ones(2, 1, R, R, R)).shape == (2, m.hparams.num_features)
        elif name == "variance_head":
            from surrogates.models.variance_head import file_sha256

            # each head names the shipped generator it describes, and that file is the one here
            base = ckpt.parent.parent / Path(m.hparams.base).relative_to("checkpoints")
            assert file_sha256(base) == m.hparams.base_sha256
            R = m.hparams.resolution
            log_var = m(torch.ones(1, 1, R, R, R), torch.tensor([2.0]), torch.tensor([20.0]))
            assert log_var.shape == (1, 1, R, R, R) and torch.isfinite(log_var).all()
        else:
            out = m(
                torch.tensor([2.0]),
                torch.tensor([20.0]),
                torch.tensor([[76.0, 0.0, 0.0]]),
                torch.tensor([[-4.0, 0.0, -2.0]]),
            )
            assert out.shape == (1, 130, 3)
            assert torch.allclose(out[0, 0], torch.tensor([76.0, 0.0, 0.0]))


def test_card_of_a_mid_run_checkpoint_quotes_its_own_epoch(tiny_checkpoints, tmp_path):
    """A checkpoint picked from epoch 0 of a longer run is described by epoch 0's validation row,
    not by the run's last one."""
    from surrogates.checkpoints.export import export_checkpoint

    metrics = tmp_path / "metrics.csv"
    metrics.write_text(
        "epoch,step,train/g,val/mse,val/psnr,val/ssim\n0,1,1.0,,,\n0,1,,0.0123,19.1,0.51\n1,3,,0.0045,23.5,0.77\n"
    )  # 2 batches per epoch
    _, card_path = export_checkpoint(Path(tiny_checkpoints["patchgan"]), tmp_path / "ship" / "model.ckpt", metrics)
    card = card_path.read_text()
    assert read_checkpoint(tmp_path / "ship" / "model.ckpt")["epoch"] == 0
    assert "## Validation at epoch 0" in card
    section = card.split("## Validation at epoch 0")[1].split("Curve")[0]
    assert "19.1" in section and "23.5" not in section
    assert "| 0 (this checkpoint) | 1 |" in card and "| 1 | 3 |" in card


def test_card_of_a_checkpoint_saved_before_its_epochs_validation_claims_no_row(tiny_checkpoints, tmp_path):
    """A checkpoint saved every N steps, inside an epoch and before that epoch's validation, is
    not described by the validation row logged after it (those are later weights)."""
    from surrogates.checkpoints.export import export_checkpoint

    ck = read_checkpoint(Path(tiny_checkpoints["patchgan"]))
    ck["epoch"], ck["batches_seen"] = 0, 22  # validation of epoch 0 logged at batch 54
    src = tmp_path / "run" / "checkpoints" / "epoch0000-step000022.ckpt"
    src.parent.mkdir(parents=True)
    torch.save(ck, src)
    metrics = tmp_path / "metrics.csv"
    metrics.write_text("epoch,step,val/mse,val/psnr,val/ssim\n0,54,0.0123,19.1,0.51\n1,109,0.0045,23.5,0.77\n")
    _, card_path = export_checkpoint(src, tmp_path / "ship" / "model.ckpt", metrics)
    card = card_path.read_text()
    assert "## Validation: none ran at this checkpoint" in card and "after 22 batches, inside epoch 0" in card
    assert "(this checkpoint)" not in card and "| 0 | 54 |" in card
    ck["batches_seen"] = 55  # saved at the epoch's end: the row is its own
    torch.save(ck, src)
    _, card_path = export_checkpoint(src, tmp_path / "ship" / "model.ckpt", metrics, force=True)
    card = card_path.read_text()
    assert "## Validation at epoch 0" in card and "| 0 (this checkpoint) | 54 |" in card


def test_the_128_ensemble_config_names_shipped_members():
    """`+ensemble=patchgan128` (make demo's 128^3 row) composes to shipped checkpoints: the
    resized 64^3 PatchGAN and the grown one whose solid mask came with its weights."""
    from evaluation.score.ensembles import ensemble_sources
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg("evaluate", ["resolution=128", "+ensemble=patchgan128", f"paths.checkpoint_dir={ROOT}"])
    (row,) = ensemble_sources(cfg.ensemble, cfg.default_slice_ckpt)
    assert row.name == "patchgan128.risk_q90" and row.combine == "risk_q90"
    assert [Path(p).parent.name for p in row.volume_ckpts] == ["patchgan", "patchgan_grown"]
    grown = load_module(row.volume_ckpts[1]).inference_generator()
    assert grown.masked_resize and 0 < float(grown.fluid.float().mean()) < 1


def test_the_64_ensemble_config_names_two_warmup_seeds_on_one_split():
    """`+ensemble=patchgan_warmup2` composes to the two shipped seeds of the warm-up recipe: both
    averaged from the hold's end, trained on the same conditions (so its held-out rows are the
    other models' held-out conditions), and different weights."""
    from evaluation.score.ensembles import ensemble_sources
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg("evaluate", ["+ensemble=patchgan_warmup2", f"paths.checkpoint_dir={ROOT}"])
    (row,) = ensemble_sources(cfg.ensemble, cfg.default_slice_ckpt)
    assert row.name == "patchgan_warmup2.expected_energy"
    assert [Path(p).name for p in row.volume_ckpts] == ["seed0.ckpt", "seed3.ckpt"]
    raws = [read_checkpoint(p) for p in row.volume_ckpts]
    for raw in raws:
        hp = raw["hyper_parameters"]
        assert hp["loss"]["adversarial_hold"] == 330 and hp["loss"]["adversarial_ramp"] == 330 and hp["ema_after_hold"]
        assert any(k.startswith("ema.") for k in raw["state_dict"])
    assert (
        raws[0]["conditions"]
        == raws[1]["conditions"]
        == read_checkpoint(ROOT / "patchgan" / "model.ckpt")["conditions"]
    )
    a, b = (r["state_dict"] for r in raws)
    assert not all(torch.equal(a[k], b[k]) for k in a if k.startswith("ema."))


def test_the_64_ensemble_with_heads_pairs_each_seed_with_its_own_head():
    """`+ensemble=patchgan_warmup2_het`: the two warm-up seeds, each beside the variance head
    trained on that file (the sha256 each head records), four members in all."""
    from evaluation.score.ensembles import ensemble_sources
    from surrogates.models.variance_head import file_sha256
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg("evaluate", ["+ensemble=patchgan_warmup2_het", f"paths.checkpoint_dir={ROOT}"])
    (row,) = ensemble_sources(cfg.ensemble, cfg.default_slice_ckpt)
    assert row.name == "patchgan_warmup2_het.expected_energy" and row.n_members == 4
    for ckpt, head in zip(row.volume_ckpts, row.variance_heads):
        assert read_checkpoint(head)["hyper_parameters"]["base_sha256"] == file_sha256(ckpt)


def test_a_model_without_adversarial_term_ships_no_discriminator(tiny_checkpoints, tmp_path):
    """No adversarial term: the module builds no discriminator, a checkpoint that still carries
    one loads, and its export leaves those weights out, the generator's untouched."""
    from surrogates.checkpoints.export import export_checkpoint

    ck = read_checkpoint(Path(tiny_checkpoints["patchgan"]))
    ck["hyper_parameters"]["loss"] = {**ck["hyper_parameters"]["loss"], "adversarial": 0.0}
    assert any(k.startswith("discriminator.") for k in ck["state_dict"])
    src = tmp_path / "run" / "checkpoints" / "last.ckpt"
    src.parent.mkdir(parents=True)
    torch.save(ck, src)
    assert load_module(src).discriminator is None
    weights, _ = export_checkpoint(src, tmp_path / "ship" / "model.ckpt")
    shipped = read_checkpoint(weights)["state_dict"]
    assert not any(k.startswith("discriminator.") for k in shipped)
    assert shipped.keys() == {k for k in ck["state_dict"] if not k.startswith("discriminator.")}
    assert all(torch.equal(shipped[k], ck["state_dict"][k]) for k in shipped)
    assert weights.stat().st_size < src.stat().st_size


def test_an_averaged_only_export_predicts_the_same_from_half_the_weights(tiny_checkpoints, tmp_path):
    from surrogates.checkpoints.export import export_checkpoint
    from surrogates.checkpoints.loading import CheckpointError, averaged_only_state_dict

    src = Path(tiny_checkpoints["patchgan"])
    full, _ = export_checkpoint(src, tmp_path / "full" / "model.ckpt")
    half, card = export_checkpoint(src, tmp_path / "half" / "model.ckpt", averaged_only=True)
    stored = read_checkpoint(half)
    assert stored["averaged_only"] is True
    assert not any(k.startswith("generator.") for k in stored["state_dict"])
    assert half.stat().st_size < 0.6 * full.stat().st_size
    assert "stores it alone" in card.read_text()
    a, b = load_module(full), load_module(half)
    for k, v in a.state_dict().items():
        if k.startswith("ema.module."):
            torch.testing.assert_close(b.state_dict()[k], v, rtol=0, atol=0)
    R = a.hparams.resolution
    s = torch.ones(1, 1, R, R)
    z = torch.zeros(1, a.inference_generator().latent_dim)
    with torch.no_grad():
        torch.testing.assert_close(
            b.inference_generator()(s, s, torch.tensor([2.0]), torch.tensor([20.0]), z),
            a.inference_generator()(s, s, torch.tensor([2.0]), torch.tensor([20.0]), z),
            rtol=0,
            atol=0,
        )
    with pytest.raises(CheckpointError, match="no averaged generator"):
        averaged_only_state_dict({"generator.w": torch.zeros(1)})
