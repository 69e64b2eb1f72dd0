"""``train(cfg)``: the plain function behind ``train.py`` (tests call it with a composed config)."""

from __future__ import annotations

from typing import Any

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from .logs import RankedLogger

log = RankedLogger(__name__)  # once per run, from global rank zero
log_every_rank = RankedLogger(__name__, rank_zero_only=False)


def instantiate_group(cfg: DictConfig | None) -> list:
    """Every entry with a ``_target_`` in a callbacks/logger group."""
    if not cfg:
        return []
    return [instantiate(c) for c in cfg.values() if isinstance(c, DictConfig) and "_target_" in c]


PREEMPTED_EXIT = 143  # 128 + SIGTERM: what a shell reports for a job the signal ended


def check_resume_kind(ckpt_path, model: L.LightningModule, name: str | None) -> None:
    """Refuse ``ckpt_path`` of another kind of model (a slice model given to ``model=patchgan``),
    or of the same kind with other tensor shapes (``model.generator.base_channels`` changed), with
    one message, instead of a page of tensor size mismatches."""
    if not ckpt_path or str(ckpt_path) in ("last", "hpc", "best"):
        return
    from surrogates.checkpoints.loading import CheckpointError, check_kind, read_checkpoint

    ck = read_checkpoint(ckpt_path)
    check_kind(ckpt_path, ck.get("module_class"), type(model).__name__, "ckpt_path")
    theirs = (ck.get("hyper_parameters") or {}).get("name")
    if name and theirs and theirs != name:
        raise CheckpointError(
            f"ckpt_path={ckpt_path}: a checkpoint of model={theirs}, but this run trains "
            f"model={name}; pass model={theirs} to resume it"
        )
    ours = model.state_dict()
    stored = ck.get("state_dict") or {}
    bad = [k for k, v in stored.items() if k in ours and tuple(getattr(v, "shape", ())) != tuple(ours[k].shape)]
    if bad:
        k = bad[0]
        raise CheckpointError(
            f"ckpt_path={ckpt_path}: {len(bad)} tensors have other shapes than this run's model (first: {k} "
            f"{tuple(stored[k].shape)} stored, {tuple(ours[k].shape)} here); resume with the "
            "options it was trained with"
        )


def resolve_last(ckpt_path, output_dir: str, model_name: str):
    """``ckpt_path=last`` outside SLURM: every run has a new folder, so Lightning's "last" (this
    run's own folder) is always empty. The newest ``last.ckpt`` of the same model's earlier runs
    is used instead, and said; none is an error, never a silent fresh start. Under SLURM a
    requeued job's own folder holds it, and Lightning's rule stands."""
    import os
    from pathlib import Path

    if str(ckpt_path) != "last" or (os.environ.get("SLURM_JOB_ID") and not os.environ.get("WAKEPLAN_IGNORE_SLURM")):
        return ckpt_path
    runs = Path(output_dir).parent
    found = [p for p in runs.glob("*/checkpoints/last.ckpt") if p.parent.parent != Path(output_dir)]
    if not found:
        raise ValueError(
            f"ckpt_path=last: no earlier run of model={model_name} has a last.ckpt under {runs}/*/checkpoints/; "
            "give ckpt_path=<file>, or leave it out to train from scratch"
        )
    newest = max(found, key=lambda p: p.stat().st_mtime)
    log.warning("ckpt_path=last: resuming from %s, the newest last.ckpt of model=%s", newest, model_name)
    return str(newest)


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

    precision, warning = training_precision(
        cfg.trainer.get("precision"), cfg.trainer.get("accelerator", "auto"), bool(cfg.get("allow_slow_bf16", False))
    )
    if warning:
        log.warning(warning)
        cfg.trainer.precision = precision  # before run_config: the checkpoint and card record what ran
    datamodule: L.LightningDataModule = instantiate(cfg.data)
    model: L.LightningModule = instantiate(cfg.model)
    give_solid_mask(model, datamodule)
    # every checkpoint records the resolved run config (plain containers: weights_only loads it)
    model.run_config = OmegaConf.to_container(cfg, resolve=True)
    if cfg.get("init_from"):
        from surrogates.training.warm_start import warm_start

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
    if getattr(model, "perceptual", None) is not None:
        from ..checkpoints.loading import load_module

        model.perceptual.prepare(load_module)  # a missing flow encoder stops here, by name, not at step 1
        if getattr(model.perceptual, "path", None):
            from ..checkpoints.loading import checkpoint_conditions

            # checked against the run's split when fitting starts (VolumeGAN.on_fit_start)
            model.perceptual.conditions = checkpoint_conditions(model.perceptual.path)
    if hasattr(model, "attach_base"):
        from ..checkpoints.loading import load_module

        model.attach_base(load_module)  # the frozen generator a variance head describes (model.base)
    ckpt_path = resolve_last(cfg.get("ckpt_path"), cfg.paths.output_dir, cfg.model.get("name"))
    check_resume_kind(ckpt_path, model, cfg.model.get("name"))
    if cfg.get("train", True):
        from lightning.pytorch.utilities.exceptions import SIGTERMException

        log.info("training %s at %s^3", cfg.model.name, cfg.data.resolution)
        try:
            trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        except SIGTERMException:
            # Lightning's SIGTERMException is a SystemExit without a code (status 0): a workflow
            # manager would take the preempted run for a finished one
            log.warning("stopped by SIGTERM; exit status %d (resume with ckpt_path=last)", PREEMPTED_EXIT)
            raise SystemExit(PREEMPTED_EXIT) from None
        log_every_rank.info("finished training %s (%d ranks)", cfg.model.name, trainer.world_size)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
    if cfg.get("test", False):
        trainer.validate(model, dataloaders=datamodule.test_dataloader())
        # the validation loop's val/<metric> keys, run on the test split: test/<metric>
        metrics.update(
            {
                "test/" + k.split("/", 1)[-1]: float(v)
                for k, v in trainer.callback_metrics.items()
                if k.startswith("val/")
            }
        )
    return metrics, objects
