"""The heteroscedastic member: a variance head on a frozen generator, and its two sigma points."""

import shutil

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from evaluation.score.ensembles import combine_members, ensemble_sources
from surrogates.checkpoints.loading import CheckpointError, load_module, read_checkpoint
from surrogates.models.variance_head import VarianceNet, sigma_points
from tests.conftest import run_checkpoint


@pytest.fixture(scope="module")
def trained_head(tiny_checkpoints, small_dataset, tmp_path_factory):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    root = tmp_path_factory.mktemp("head")
    cfg = compose_cfg(
        overrides=[
            "model=variance_head",
            f"model.base={tiny_checkpoints['patchgan']}",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            "data.batch_size=2",
            f"paths.root_dir={root}",
            "trainer.max_epochs=1",
            "trainer.limit_train_batches=2",
            "trainer.limit_val_batches=1",
            "~logger",
        ]
    )
    metrics, _ = train(cfg)
    return run_checkpoint(root, "variance_head"), metrics


def test_the_head_checkpoint_holds_only_the_head_and_names_its_generator(trained_head, tiny_checkpoints):
    from surrogates.models.variance_head import file_sha256

    path, metrics = trained_head
    ck = read_checkpoint(path)
    assert ck["module_class"] == "VarianceHeadModule"
    assert ck["state_dict"] and all(k.startswith("head.") for k in ck["state_dict"])
    assert ck["hyper_parameters"]["base_sha256"] == file_sha256(tiny_checkpoints["patchgan"])
    assert np.isfinite(metrics["val/nll"]) and 0.0 <= metrics["val/wake_coverage90"] <= 1.0


def test_gaussian_nll_learns_where_the_error_is_large():
    """Errors of sd 0.05 U in one half of the box and 0.005 U in the other: the head's sigma
    follows them (a constant would be the NLL's answer only if it could not tell them apart)."""
    torch.manual_seed(0)
    R = 8
    net = VarianceNet(R, width=8, dilations=(1, 1), stride=1)
    opt = torch.optim.Adam(net.parameters(), lr=2e-2)
    mean = torch.ones(4, 1, R, R, R)
    sd = torch.full_like(mean, 0.005)
    sd[..., : R // 2] = 0.05
    s, a = torch.full((4,), 2.0), torch.full((4,), 20.0)
    for _ in range(300):
        real = mean + sd * torch.randn_like(mean)
        loss = F.gaussian_nll_loss(mean, real, net(mean, s, a).exp(), full=True)
        opt.zero_grad()
        loss.backward()
        opt.step()
    sigma = (0.5 * net(mean, s, a)).exp().detach()
    big, small = sigma[..., : R // 2].median().item(), sigma[..., R // 2 :].median().item()
    assert 0.03 < big < 0.08 and 0.002 < small < 0.01


def test_two_sigma_points_carry_the_gaussian_expected_energy():
    """mu +- sigma: their mean v^2 is mu^2 + sigma^2, so expected_energy plans on E[v^2]."""
    log_var = torch.log(torch.tensor(0.04))  # sigma 0.2 U
    head = lambda f, s, a: torch.full_like(f, float(log_var))  # noqa: E731
    mu = torch.full((1, 1, 4, 4, 4), 3.0)  # m/s at U = 2 m/s: sigma = 0.4 m/s
    pts = sigma_points(head, mu, 2.0, 10.0)
    assert pts.shape == (2, 1, 4, 4, 4)
    assert torch.allclose(pts[0], torch.full_like(pts[0], 2.6)) and torch.allclose(pts[1], torch.full_like(pts[1], 3.4))
    planned = combine_members(pts[:, 0].numpy(), "expected_energy")
    assert np.allclose(planned, np.sqrt(9.0 + 0.16), atol=1e-5)
    # a voxel slower than its sigma is clamped at rest, never negative
    assert (sigma_points(head, torch.full((1, 1, 2, 2, 2), 0.1), 2.0, 10.0) >= 0).all()


def test_an_ensemble_member_with_a_head_is_two_fields_and_refuses_another_generator(
    trained_head, tiny_checkpoints, tmp_path
):
    head_path, _ = trained_head
    s = str(tiny_checkpoints["slice2d"])
    ck = str(tiny_checkpoints["patchgan"])
    rows = ensemble_sources({"h": {"ckpt": [ck], "variance_head": [str(head_path)], "combine": ["expected_energy"]}}, s)
    plain = ensemble_sources({"p": {"ckpt": [ck], "combine": ["expected_energy"]}}, s)[0]
    assert rows[0].n_members == 2 and rows[0].fingerprint != plain.fingerprint
    fields, _ = rows[0].member_fields(2.0, 20.0, 32)
    mu, _ = plain.member_fields(2.0, 20.0, 32)
    assert fields.shape == (2, 32, 32, 32) and (fields[0] <= fields[1]).all() and (fields[1] > fields[0]).any()
    # the two straddle the generator's own field (up to the clamp at rest)
    assert np.allclose(0.5 * (fields[0] + fields[1])[mu[0] > 0.5], mu[0][mu[0] > 0.5], atol=1e-4)
    # beside another generator file it is refused by name
    other = tmp_path / "other.ckpt"
    shutil.copy(tiny_checkpoints["gan2d3d_sa"], other)
    bad = ensemble_sources(
        {"b": {"ckpt": [str(other)], "variance_head": [str(head_path)], "combine": ["expected_energy"]}}, s
    )[0]
    with pytest.raises(CheckpointError, match="variance head of the generator with sha256"):
        bad.member_fields(2.0, 20.0, 32)
    with pytest.raises(ValueError, match="one head per ckpt"):
        ensemble_sources({"c": {"ckpt": [ck, str(other)], "variance_head": [str(head_path)]}}, s)


def test_training_refuses_a_base_that_changed(trained_head, tiny_checkpoints, tmp_path):
    from surrogates.models.variance_head import VarianceHeadModule

    moved = tmp_path / "base.ckpt"
    shutil.copy(tiny_checkpoints["gan2d3d_sa"], moved)
    hp = dict(read_checkpoint(trained_head[0])["hyper_parameters"], base=str(moved))
    with pytest.raises(ValueError, match="a variance head describes one generator file only"):
        VarianceHeadModule(**hp).attach_base(load_module)
