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


def train(cfg: DictConfig) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fit (and optionally test) the configured model; returns (metrics, objects)."""
    L.seed_everything(cfg.seed, workers=True)
    datamodule: L.LightningDataModule = instantiate(cfg.data)
    model: L.LightningModule = instantiate(cfg.model)
    # every checkpoint records the resolved run config (plain containers: weights_only loads it)
    model.run_config = OmegaConf.to_container(cfg, resolve=True)
    fast = bool(cfg.trainer.get("fast_dev_run", False))
    callbacks = instantiate_group(cfg.get("callbacks"))
    loggers = [] if fast else instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    objects = {"cfg": cfg, "datamodule": datamodule, "model": model, "trainer": trainer}
    if cfg.get("train", True):
        log.info("training %s at %s^3", cfg.model.name, cfg.data.resolution)
        trainer.fit(model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=True)
        log.info("rank %d of %d finished training %s", trainer.global_rank, trainer.world_size, cfg.model.name)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
    if cfg.get("test", False):
        trainer.validate(model, dataloaders=datamodule.test_dataloader())
        metrics.update({f"test/{k}": float(v) for k, v in trainer.callback_metrics.items()})
    return metrics, objects
