from pathlib import Path

import pytest
from hydra.utils import instantiate

from tests.hydra_utils import CONF, compose_cfg

GROUPS = {
    g: sorted(p.stem for p in (Path(CONF) / g).glob("*.yaml"))
    for g in ("model", "trainer", "experiment", "debug", "data", "callbacks", "logger", "paths")
}


@pytest.mark.parametrize("model", [m for m in GROUPS["model"] if m in ("patchgan", "patchgan_warmup", "gan2d3d_sa")])
def test_volume_model_configs_generate_at_the_data_resolution(model, tmp_path):
    """The config's interpolations give a generator whose output has the data's resolution."""
    import torch

    cfg = compose_cfg(overrides=[f"model={model}", "data.resolution=32", f"paths.root_dir={tmp_path}"])
    m = instantiate(cfg.model).eval()
    planes = torch.ones(2, 1, 32, 32)
    with torch.no_grad():
        out = m.generator(planes, planes, torch.tensor([1.0, 4.0]), torch.tensor([0.0, 40.0]))
    assert out.shape == (2, 1, 32, 32, 32) and torch.isfinite(out).all()


def test_cpu_trainer_config_runs_on_the_cpu_in_its_precision():
    from lightning.pytorch.accelerators import CPUAccelerator

    cfg = compose_cfg(overrides=["trainer=cpu", "trainer.precision=bf16-mixed"])
    t = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert isinstance(t.accelerator, CPUAccelerator) and t.precision == "bf16-mixed"


@pytest.mark.parametrize("experiment", GROUPS["experiment"])
def test_experiment_configs_compose(experiment):
    for model in ("patchgan", "gan2d3d_sa"):
        cfg = compose_cfg(overrides=[f"experiment={experiment}", f"model={model}"])
        assert cfg.model.generator.resolution == cfg.data.resolution
    if experiment == "paper":
        # the batch size is each model's own paper_batch_size, through the interpolation
        assert compose_cfg(overrides=["experiment=paper", "model=patchgan"]).data.batch_size == 4
        assert compose_cfg(overrides=["experiment=paper", "model=gan2d3d_sa"]).data.batch_size == 2
    if experiment == "extrapolation":
        # kept out of the sweep study's glob over outputs/train/
        cfg = compose_cfg(overrides=["experiment=extrapolation", "model=patchgan", "data.holdout_angle=[45,50]"])
        assert cfg.task_name == "extrapolation" and "/outputs/extrapolation/patchgan/" in str(cfg.paths.output_dir)
        assert list(cfg.data.holdout_angle) == [45, 50] and cfg.data.resolution == 32


@pytest.mark.parametrize("debug", GROUPS["debug"])
def test_debug_configs_build_a_trainer(debug):
    """Every debug config gives a Trainer here (fdr: one batch; limit/overfit: few batches)."""
    cfg = compose_cfg(overrides=[f"debug={debug}"])
    t = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert t.fast_dev_run or t.limit_train_batches != 1.0 or t.overfit_batches > 0


def test_callbacks_and_loggers_instantiate(tmp_path):
    cfg = compose_cfg(overrides=[f"paths.root_dir={tmp_path}"])
    for group in ("callbacks", "logger"):
        for c in cfg[group].values():
            instantiate(c)
    assert (
        "outputs/train/patchgan/" in cfg.callbacks.model_checkpoint.dirpath
        and cfg.callbacks.model_checkpoint.dirpath.endswith("/checkpoints")
    )


def test_data_config_splits_the_conditions_by_its_fractions(small_dataset, tmp_path):
    cfg = compose_cfg(
        overrides=[
            f"paths.root_dir={tmp_path}",
            f"data.path={small_dataset}",
            "data.resolution=32",
            "data.build_if_missing=false",
            "data.fractions=[0.5,0.25,0.25]",
        ]
    )
    dm = instantiate(cfg.data)
    dm.setup("fit")
    rec = dm.conditions_record()
    assert (len(rec["train"]), len(rec["val"]), len(rec["test"])) == (6, 3, 3)  # of 12 conditions
    assert not set(map(tuple, rec["train"])) & set(map(tuple, rec["test"]))


def test_hparams_search_and_slurm_launcher_compose():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "train",
            overrides=["hparams_search=optuna", "hydra/launcher=slurm", "trainer=ddp"],
            return_hydra_config=True,
        )
    assert cfg.optimized_metric == "val/psnr"
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper") and "model.r1_gamma" in cfg.hydra.sweeper.params
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher") and cfg.hydra.launcher.gpus_per_node == 4


def test_plain_trainer_keys_need_no_plus():
    cfg = compose_cfg(
        overrides=[
            "trainer.max_steps=10",
            "trainer.limit_train_batches=2",
            "trainer.limit_val_batches=1",
            "trainer.val_check_interval=0.5",
            "trainer.accumulate_grad_batches=1",
        ]
    )
    t = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert t.max_steps == 10 and t.limit_train_batches == 2 and t.val_check_interval == 0.5


def test_ddp_config_finds_unused_parameters():
    cfg = compose_cfg(overrides=["trainer=ddp"])
    assert cfg.trainer.strategy == "ddp_find_unused_parameters_true"


def test_debug_fdr_keeps_the_chosen_accelerator():
    gpu = compose_cfg(overrides=["trainer=gpu", "debug=fdr"])
    assert gpu.trainer.accelerator == "gpu" and gpu.trainer.fast_dev_run is True and gpu.trainer.devices == 1
    assert compose_cfg(overrides=["debug=fdr"]).trainer.accelerator == "cpu"


def test_warmup_config_is_the_shipped_recipe_plus_the_warmup():
    base = compose_cfg(overrides=["model=patchgan"]).model
    warm = compose_cfg(overrides=["model=patchgan_warmup"]).model
    assert (warm.loss.adversarial_hold, warm.loss.adversarial_ramp, warm.ema_after_hold) == (330, 330, True)
    assert (base.loss.adversarial_hold, base.loss.adversarial_ramp, base.ema_after_hold) == (0, 0, False)
    differ = {k for k in base if base[k] != warm[k]} | {f"loss.{k}" for k in base.loss if base.loss[k] != warm.loss[k]}
    assert differ == {"name", "loss", "ema_after_hold", "loss.adversarial_hold", "loss.adversarial_ramp"}
