"""Training callbacks beyond Lightning's own: a killed or preempted run loses little work.

Registered in ``conf/callbacks/default.yaml``.
"""

from __future__ import annotations

import time
from pathlib import Path

import lightning as L
from lightning.pytorch.utilities.exceptions import SIGTERMException

from ..hardware import hardware_description
from .logs import RankedLogger

log = RankedLogger(__name__)


class PreemptionCheckpoint(L.Callback):
    """Write ``<dirpath>/last.ckpt`` every ``every_minutes`` of training and when the run is
    stopped by SIGTERM (``timeout``, ``kill``, a SLURM preemption or time limit).

    Lightning's own ``ModelCheckpoint(train_time_interval=...)`` is ignored under manual
    optimisation (every GAN here), hence this callback. The file is the one
    ``ModelCheckpoint(save_last=True)`` writes at epoch ends, so ``ckpt_path=last`` (or the
    file's path) resumes from whichever is newer, mid-epoch included. Lightning turns SIGTERM into
    a ``SIGTERMException`` after the current batch, so the saved state is consistent.
    """

    def __init__(self, dirpath: str, every_minutes: float | None = 5.0, check_every_n_batches: int = 10):
        self.dirpath = Path(dirpath)
        self.every_s = None if not every_minutes else 60.0 * float(every_minutes)
        self.check_every = max(1, int(check_every_n_batches))
        self._last = time.monotonic()

    @property
    def path(self) -> Path:
        return self.dirpath / "last.ckpt"

    def on_train_start(self, trainer, pl_module) -> None:
        self._last = time.monotonic()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if self.every_s is None or batch_idx % self.check_every:
            return
        # every rank must take the same decision: saving is a collective under DDP
        due = trainer.strategy.broadcast(time.monotonic() - self._last >= self.every_s)
        if due:
            trainer.save_checkpoint(self.path, weights_only=False)  # the full state: a resume needs the optimisers
            self._last = time.monotonic()

    def on_exception(self, trainer, pl_module, exception: BaseException) -> None:
        if isinstance(exception, SIGTERMException):
            trainer.save_checkpoint(self.path, weights_only=False)  # the full state: a resume needs the optimisers
            log.warning(
                "SIGTERM: saved %s at global step %d; resume with ckpt_path=%s",
                self.path,
                trainer.global_step,
                self.path,
            )


class Provenance(L.Callback):
    """Every checkpoint of every module records where it came from: the conditions its run trains
    and validates on (the datamodule's ``conditions_record``), the resolved run config that
    ``train()`` gives the module, and the hardware, measured when the file is written.

    ``evaluate.py`` reads the conditions to keep the headline on held-out conditions; the export
    command's model card quotes the hardware.
    """

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict) -> None:
        record = getattr(trainer.datamodule, "conditions_record", None) if trainer.datamodule is not None else None
        if callable(record):
            checkpoint["conditions"] = record()
        cfg = getattr(pl_module, "run_config", None)
        if cfg is not None:
            checkpoint["run_config"] = cfg
        if getattr(pl_module, "warm_start", None):
            checkpoint["warm_start"] = pl_module.warm_start
        checkpoint["hardware"] = hardware_description()
