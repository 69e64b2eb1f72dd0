"""The perceptual term on the project's own flow encoder (issue 41)."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from surrogates.checkpoints.loading import load_module
from surrogates.models.perceptual import FlowFeatureLoss, build_perceptual

REPO = Path(__file__).resolve().parents[3]
ENCODER = REPO / "checkpoints" / "fid_encoder" / "model.ckpt"


@pytest.fixture(scope="module")
def loss():
    term = FlowFeatureLoss(str(ENCODER))
    term.prepare(load_module)
    return term


def _pair(R=32, seed=0):
    g = torch.Generator().manual_seed(seed)
    real = 1.0 + 0.02 * torch.randn(2, 1, R, R, R, generator=g)
    fake = real.clone()
    fake[:, :, R // 2 :, R // 3 : R // 2] -= 0.1  # a wake the prediction has and the truth has not
    return fake.requires_grad_(True), real


def test_the_term_is_zero_on_equal_fields_and_positive_and_differentiable_on_different_ones(loss):
    fake, real = _pair()
    assert loss(real, real).item() == pytest.approx(0.0, abs=1e-7)
    value = loss(fake, real)
    assert value.item() > 1e-4
    value.backward()
    assert fake.grad is not None and fake.grad.abs().sum() > 0
    # the two planes of a slice model's output (B, 2, R, R) go through the same encoder
    planes = real[:, :, :, :, 16].expand(-1, 2, -1, -1).contiguous()
    assert loss(planes, planes).item() == pytest.approx(0.0, abs=1e-7)
    assert loss(planes - 0.05, planes).item() > 0


def test_the_encoder_stays_frozen_outside_the_state_and_is_recorded_by_hash(loss):
    assert loss.state_dict() == {}  # never enters a surrogate's checkpoint
    assert all(not p.requires_grad for p in loss._encoder[0].parameters())
    rec = loss.describe()
    assert rec["backbone"] == "flow_encoder" and rec["active"] and len(rec["sha256"]) == 64


def test_layer_weights_choose_the_stages(loss):
    fake, real = _pair()
    only_first = FlowFeatureLoss(str(ENCODER), (1.0, 0.0, 0.0))  # the shipped encoder (32^3) has 3 stages
    only_last = FlowFeatureLoss(str(ENCODER), (0.0, 0.0, 1.0))
    only_first.prepare(load_module)
    only_last.prepare(load_module)
    a, b = only_first(fake, real).item(), only_last(fake, real).item()
    assert a > 0 and b > 0 and a != pytest.approx(b)
    assert loss(fake, real).item() >= max(a, b)
    with pytest.raises(ValueError, match="perceptual_layers"):
        FlowFeatureLoss(str(ENCODER), (0.0, 0.0))
    with pytest.raises(ValueError, match="4 weights, but the encoder"):
        FlowFeatureLoss(str(ENCODER), (1.0, 1.0, 1.0, 1.0)).prepare(load_module)


@pytest.mark.slow  # a train.py subprocess: about a minute on 2 cores
def test_a_missing_backbone_is_one_named_line(tmp_path):
    term = build_perceptual({"perceptual_backbone": "flow_encoder", "flow_encoder": str(tmp_path / "none.ckpt")})
    with pytest.raises(FileNotFoundError, match=r"model.loss.flow_encoder=.*none.ckpt: no flow encoder there"):
        term.prepare(load_module)
    with pytest.raises(ValueError, match="perceptual_backbone='inception'"):
        build_perceptual({"perceptual_backbone": "inception"})
    r = subprocess.run(
        [
            sys.executable,
            "train.py",
            "model=patchgan",
            "experiment=smoke",
            f"paths.root_dir={tmp_path}",
            "model.loss.perceptual=1.0",
            f"model.loss.flow_encoder={tmp_path / 'none.ckpt'}",
            "trainer.max_steps=2",
            "~logger",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2, r.stderr[-800:]
    err = [l for l in r.stderr.splitlines() if l.startswith("train.py: error")]
    assert len(err) == 1 and "no flow encoder there" in err[0] and "Traceback" not in r.stderr


def test_the_shipped_encoder_never_saw_the_held_out_conditions():
    """Its split, rebuilt from its own hyperparameters on the condition grid it was built with,
    holds none of the shipped surrogates' test conditions."""
    from surrogates.checkpoints.loading import checkpoint_conditions, read_checkpoint
    from surrogates.data.datamodule import split_conditions
    from surrogates.data.ranges import condition_grid

    dm = read_checkpoint(ENCODER)["datamodule_hyper_parameters"]
    sp, an = condition_grid(dm["build_speeds"], dm["build_angles"])
    split = split_conditions(sp, an, dm["fractions"], dm["seed"])
    seen = {(round(float(sp[i]), 3), round(float(an[i]), 3)) for i in list(split.train) + list(split.val)}
    for model in ("patchgan", "gan2d3d_sa", "slice2d"):
        rec = checkpoint_conditions(REPO / "checkpoints" / model / "model.ckpt")
        held_out = {(round(float(s), 3), round(float(a), 3)) for s, a in rec["test"]}
        assert len(held_out) == 55 and not (held_out & seen), model


RANS_ENCODER = REPO / "checkpoints" / "fid_encoder_rans" / "model.ckpt"


def test_the_rans_encoder_trained_on_the_rans_training_split_only():
    """The RANS flow encoder's record names the RANS source, and none of the conditions it trained
    or validated on is a held-out condition of either shipped RANS split (64^3 or 128^3)."""
    import json

    from surrogates.checkpoints.loading import checkpoint_conditions

    rec = checkpoint_conditions(RANS_ENCODER)
    assert rec["source"].startswith("openfoam-"), rec["source"]
    seen = {(round(float(s), 3), round(float(a), 3)) for s, a in list(rec["train"]) + list(rec["val"])}
    assert len(rec["train"]) == 66, len(rec["train"])
    for res in (64, 128):
        split = json.loads((REPO / "datasets" / "rans_v1" / f"split_{res}.json").read_text())
        held_out = {(round(float(s), 3), round(float(a), 3)) for s, a in split["test"]}
        assert len(held_out) == 22 and not (held_out & seen), res


def test_an_encoder_from_another_source_or_that_saw_held_out_conditions_is_refused():
    from surrogates.models.perceptual import check_encoder_conditions

    run = {
        "source": "openfoam-v1912-simpleFoam-kOmegaSST",
        "train": [[1.0, 0.0]],
        "val": [[2.0, 0.0]],
        "test": [[3.0, 10.0], [4.0, 20.0]],
    }
    own = {"source": run["source"], "train": [[1.0, 0.0]], "val": [[2.0, 0.0]], "test": [[3.0, 10.0]]}
    check_encoder_conditions("enc.ckpt", own, run)  # its own split: accepted
    with pytest.raises(
        ValueError, match=r"enc\.ckpt.*source 'synthetic-wake-v3'.*expected this run's data source 'openfoam"
    ):
        check_encoder_conditions("enc.ckpt", {**own, "source": "synthetic-wake-v3"}, run)
    with pytest.raises(ValueError, match=r"1 of this run's held-out conditions.*\(4\.0, 20\.0\)"):
        check_encoder_conditions("enc.ckpt", {**own, "val": [[2.0, 0.0], [4.0, 20.0]]}, run)


@pytest.mark.slow  # a train.py subprocess: about a minute on 2 cores
def test_training_refuses_an_encoder_from_another_source(tmp_path):
    """The RANS encoder on synthetic fields stops train.py before the first step, in one line."""
    r = subprocess.run(
        [
            sys.executable,
            "train.py",
            "model=patchgan",
            "experiment=smoke",
            f"paths.root_dir={tmp_path}",
            "model.loss.perceptual=1.0",
            f"model.loss.flow_encoder={RANS_ENCODER}",
            "trainer.max_steps=2",
            "~logger",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2, r.stderr[-800:]
    err = [l for l in r.stderr.splitlines() if l.startswith("train.py: error")]
    assert (
        len(err) == 1
        and "fid_encoder_rans" in err[0]
        and "expected this run's data source 'synthetic-wake-v3'" in err[0]
    ), err
    assert "Traceback" not in r.stderr
