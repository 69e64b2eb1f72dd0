from pathlib import Path

import pytest
from hydra.utils import instantiate

from tests.hydra_utils import CONF, compose_cfg

GROUPS = {g: sorted(p.stem for p in (Path(CONF) / g).glob("*.yaml")) for g in ("model", "trainer", "experiment", "debug", "data", "callbacks", "logger", "paths")}


@pytest.mark.parametrize("model", GROUPS["model"])
def test_model_configs_compose_and_build(model, tmp_path):
    cfg = compose_cfg(overrides=[f"model={model}", "data.resolution=32", f"paths.root_dir={tmp_path}"])
    m = instantiate(cfg.model)
    assert m.hparams.name == cfg.model.name


@pytest.mark.parametrize("trainer", GROUPS["trainer"])
def test_trainer_configs_compose(trainer):
    cfg = compose_cfg(overrides=[f"trainer={trainer}"])
    assert cfg.trainer._target_ == "lightning.Trainer"
    if trainer == "cpu":
        instantiate(cfg.trainer, logger=False, enable_checkpointing=False)


@pytest.mark.parametrize("experiment", GROUPS["experiment"])
def test_experiment_configs_compose(experiment):
    for model in ("patchgan", "gan2d3d_sa"):
        cfg = compose_cfg(overrides=[f"experiment={experiment}", f"model={model}"])
        assert cfg.model.generator.resolution == cfg.data.resolution
    if experiment == "paper":
        assert cfg.data.resolution == 128 and cfg.model.optimizer_g.lr == pytest.approx(4e-5)
        assert cfg.trainer.max_epochs == 550 and cfg.model.loss.mse == 200 and cfg.model.loss.gmse == 200
        assert compose_cfg(overrides=["experiment=paper", "model=patchgan"]).data.batch_size == 4
        assert compose_cfg(overrides=["experiment=paper", "model=gan2d3d_sa"]).data.batch_size == 2
    if experiment == "extrapolation":
        # kept out of the sweep study's glob over outputs/train/
        cfg = compose_cfg(overrides=["experiment=extrapolation", "model=patchgan", "data.holdout_angle=[45,50]"])
        assert cfg.task_name == "extrapolation" and "/outputs/extrapolation/patchgan/" in str(cfg.paths.output_dir)
        assert list(cfg.data.holdout_angle) == [45, 50] and cfg.data.resolution == 32


@pytest.mark.parametrize("debug", GROUPS["debug"])
def test_debug_configs_compose(debug):
    compose_cfg(overrides=[f"debug={debug}"])


def test_callbacks_and_loggers_instantiate(tmp_path):
    cfg = compose_cfg(overrides=[f"paths.root_dir={tmp_path}"])
    for group in ("callbacks", "logger"):
        for c in cfg[group].values():
            instantiate(c)
    assert "outputs/train/patchgan/" in cfg.callbacks.model_checkpoint.dirpath and cfg.callbacks.model_checkpoint.dirpath.endswith("/checkpoints")


def test_data_config_builds_datamodule(tmp_path):
    cfg = compose_cfg(overrides=[f"paths.root_dir={tmp_path}"])
    dm = instantiate(cfg.data)
    assert dm.hparams.resolution == 64 and dm.hparams.build_speeds == "0.1:5.0:0.1"


def test_hparams_search_and_slurm_launcher_compose():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("train", overrides=["hparams_search=optuna", "hydra/launcher=slurm", "trainer=ddp"], return_hydra_config=True)
    assert cfg.optimized_metric == "val/psnr"
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper") and "model.r1_gamma" in cfg.hydra.sweeper.params
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher") and cfg.hydra.launcher.gpus_per_node == 4


def test_plain_trainer_keys_need_no_plus():
    cfg = compose_cfg(overrides=["trainer.max_steps=10", "trainer.limit_train_batches=2", "trainer.limit_val_batches=1", "trainer.val_check_interval=0.5", "trainer.accumulate_grad_batches=1"])
    assert cfg.trainer.max_steps == 10 and cfg.trainer.limit_train_batches == 2


def test_ddp_config_finds_unused_parameters():
    cfg = compose_cfg(overrides=["trainer=ddp"])
    assert cfg.trainer.strategy == "ddp_find_unused_parameters_true"


def test_debug_fdr_keeps_the_chosen_accelerator():
    gpu = compose_cfg(overrides=["trainer=gpu", "debug=fdr"])
    assert gpu.trainer.accelerator == "gpu" and gpu.trainer.fast_dev_run is True and gpu.trainer.devices == 1
    assert compose_cfg(overrides=["debug=fdr"]).trainer.accelerator == "cpu"
