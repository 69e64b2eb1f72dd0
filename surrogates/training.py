"""``train(cfg)``: the plain function behind ``train.py`` (tests call it with a composed config)."""

from __future__ import annotations

import logging
from typing import Any

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)


def instantiate_group(cfg: DictConfig | None) -> list:
    """Every entry with a ``_target_`` in a callbacks/logger group."""
    if not cfg:
        return []
    return [instantiate(c) for c in cfg.values() if isinstance(c, DictConfig) and "_target_" in c]


def check_resume_kind(ckpt_path, model: L.LightningModule, name: str | None) -> None:
    """Refuse ``ckpt_path`` of another kind of model (a slice model given to ``model=patchgan``)
    with one message naming both, instead of a page of tensor size mismatches."""
    if not ckpt_path or str(ckpt_path) in ("last", "hpc", "best"):
        return
    from surrogates.checkpoints import CheckpointError, check_kind, read_checkpoint

    ck = read_checkpoint(ckpt_path)
    check_kind(ckpt_path, ck.get("module_class"), type(model).__name__, "ckpt_path")
    theirs = (ck.get("hyper_parameters") or {}).get("name")
    if name and theirs and theirs != name:
        raise CheckpointError(f"ckpt_path={ckpt_path}: a checkpoint of model={theirs}, but this run trains model={name}; pass model={theirs} to resume it")


def give_solid_mask(model, datamodule) -> None:
    """Networks that need the grid's solid mask (``wants_solid``: the grown generator's masked
    resize) get the training set's, the averaged copy included; it is saved with their weights."""
    from surrogates.data import load_dataset

    wanting = [m for m in model.modules() if getattr(m, "wants_solid", False)]
    if not wanting:
        return
    datamodule.prepare_data()
    solid = load_dataset(datamodule.hparams.path).solid
    for m in wanting:
        m.set_solid(solid)


def train(cfg: DictConfig) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fit (and optionally test) the configured model; returns (metrics, objects)."""
    L.seed_everything(cfg.seed, workers=True)
    from surrogates.hardware import training_precision

    precision, warning = training_precision(cfg.trainer.get("precision"), cfg.trainer.get("accelerator", "auto"), bool(cfg.get("allow_slow_bf16", False)))
    if warning:
        log.warning(warning)
        cfg.trainer.precision = precision  # before run_config: the checkpoint and card record what ran
    datamodule: L.LightningDataModule = instantiate(cfg.data)
    model: L.LightningModule = instantiate(cfg.model)
    give_solid_mask(model, datamodule)
    # every checkpoint records the resolved run config (plain containers: weights_only loads it)
    model.run_config = OmegaConf.to_container(cfg, resolve=True)
    if cfg.get("init_from"):
        from surrogates.warm_start import warm_start

        model.warm_start = warm_start(model, cfg.init_from).describe()  # resuming (ckpt_path) overwrites it
    fast = bool(cfg.trainer.get("fast_dev_run", False))
    callbacks = instantiate_group(cfg.get("callbacks"))
    if cfg.trainer.get("enable_progress_bar") is False:
        # Lightning refuses a progress-bar callback beside enable_progress_bar=False; the flag wins
        from lightning.pytorch.callbacks import ProgressBar

        callbacks = [c for c in callbacks if not isinstance(c, ProgressBar)]
    loggers = [] if fast else instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    objects = {"cfg": cfg, "datamodule": datamodule, "model": model, "trainer": trainer}
    check_resume_kind(cfg.get("ckpt_path"), model, cfg.model.get("name"))
    if cfg.get("train", True):
        log.info("training %s at %s^3", cfg.model.name, cfg.data.resolution)
        trainer.fit(model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=True)
        log.info("rank %d of %d finished training %s", trainer.global_rank, trainer.world_size, cfg.model.name)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
    if cfg.get("test", False):
        trainer.validate(model, dataloaders=datamodule.test_dataloader())
        # the validation loop's val/<metric> keys, run on the test split: test/<metric>
        metrics.update({"test/" + k.split("/", 1)[-1]: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("val/")})
    return metrics, objects
