"""The presets of the documented RANS commands compose to the shipped files and settings."""

from pathlib import Path

import pytest

from tests.hydra_utils import compose_cfg

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("res", [64, 128])
def test_the_rans_evaluation_preset_names_shipped_files_and_the_headline_settings(res):
    cfg = compose_cfg("evaluate", overrides=[f"+preset=rans_{res}"])
    assert cfg.resolution == res and cfg.build_if_missing is False
    for path in (cfg.dataset, *cfg.ckpt, cfg.fid_encoder):
        assert (ROOT / path).exists(), path
    assert cfg.dataset.endswith(f"rans_{res}.h5")
    assert cfg.eval.conditions == "test" and cfg.slice_ckpt is None and cfg.eval.impose_slices is None
    # the checkpoint says how it is run: its slice model and the two settings, from its inference.json
    from evaluation.score.options import EvalOptions
    from evaluation.score.selection import checkpoint_sources

    (row,) = checkpoint_sources(cfg.ckpt, cfg.slice_ckpt, EvalOptions.from_config(cfg.eval).row_inference)
    assert Path(row.slice_ckpt) == (ROOT / "checkpoints" / "slice2d_rans" / "model.ckpt").resolve()
    assert (
        row.inference.impose_slices is True
        and row.inference.symmetry == ("y", "z")
        and row.settings_from == "inference.json"
    )
    # a setting given on the command line wins over the checkpoint's
    plain = EvalOptions.from_config(
        compose_cfg("evaluate", overrides=[f"+preset=rans_{res}", "eval.impose_slices=false", "eval.symmetry=[]"]).eval
    )
    (row,) = checkpoint_sources(cfg.ckpt, None, plain.row_inference)
    assert row.inference.impose_slices is False and row.inference.symmetry == ()
    assert cfg.path_nn.current_nn is None and cfg.eval.compare_train is False
    # a key given after the preset still wins
    assert compose_cfg("evaluate", overrides=[f"+preset=rans_{res}", "eval.conditions=val"]).eval.conditions == "val"


def test_training_on_rans_is_one_flag_and_the_shipped_recipes_two_at_most():
    cfg = compose_cfg("train", overrides=["data=rans"])
    assert (ROOT / cfg.data.path).exists() and (ROOT / cfg.data.split_file).exists()
    assert cfg.data.resolution == 128 and cfg.data.build_if_missing is False
    fine = compose_cfg("train", overrides=["experiment=rans_finetune"])
    assert fine.model.name == "patchgan_grown" and fine.data.split_file == cfg.data.split_file
    assert (ROOT / fine.init_from).exists() and fine.model.loss.shear_share == 0.85 and fine.model.generator.train_base
    sl = compose_cfg("train", overrides=["experiment=rans_slice"])
    assert sl.model.name == "slice2d" and sl.model.loss.adversarial == 0 and sl.trainer.max_epochs == 400
    sa = compose_cfg("train", overrides=["experiment=rans_gan2d3d"])
    assert sa.model.name == "gan2d3d_sa_grown" and sa.data.split_file == cfg.data.split_file
    assert (ROOT / sa.init_from).exists() and sa.model.loss.shear_share == 0.85 and sa.model.generator.train_base
    # the first truth stays one flag away, for the checkpoints trained on it
    v1 = compose_cfg("train", overrides=["experiment=rans_finetune", "data=rans_v1"])
    assert "rans_v1" in v1.data.path and (ROOT / v1.data.path).exists() and (ROOT / v1.data.split_file).exists()


def test_the_v2_rans_preset_names_the_checkpoints_trained_on_v2_and_their_own_settings():
    cfg = compose_cfg("evaluate", overrides=["+preset=rans_v2_128"])
    assert cfg.dataset.endswith("datasets/rans/rans_128.h5") and (ROOT / cfg.dataset).exists()
    assert [Path(c).parent.name for c in cfg.ckpt] == ["patchgan_grown_rans_v2", "gan2d3d_sa_rans_v2"]
    assert all((ROOT / c).exists() for c in [*cfg.ckpt, cfg.path_nn.current_nn, cfg.path_nn.cfd_nn])
    # each runs as its inference.json says: the v2 slice model, its planes, no mirror planes
    assert cfg.slice_ckpt is None and cfg.eval.symmetry is None and cfg.eval.impose_slices is None
    from surrogates.checkpoints.run_settings import read_run_settings

    for c in cfg.ckpt:
        s = read_run_settings(ROOT / c)
        assert s.impose_slices and not s.symmetry and Path(s.slice_ckpt).parent.name == "slice2d_rans_v2"
