"""Train a surrogate: ``python train.py model=patchgan [experiment=cpu_small] [trainer=gpu]``.

Models: slice2d, patchgan, gan2d3d_sa (conf/model/). Checkpoints: the run's folder,
outputs/train/<model>/<run id>/checkpoints/; ship one with ``python -m surrogates.checkpoints export``.
Resume: ``python train.py model=patchgan ckpt_path=outputs/train/patchgan/<run id>/checkpoints/last.ckpt``
(``last.ckpt`` is rewritten every 5 minutes and on SIGTERM). Bad input ends with one line naming
the option or file (``WAKEPLAN_TRACEBACK=1`` for the traceback).
"""

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from surrogates.cli import one_line_errors
from surrogates.training.fit import train


def check_multirun_ddp(cfg: DictConfig, hc) -> None:
    """``-m`` with DDP on the basic launcher: Lightning starts each rank by re-running this
    command line, so every rank child would re-run the whole sweep. Refused; a cluster launcher
    (hydra/launcher=slurm) gives each job its own processes."""
    from hydra.types import RunMode

    strategy = str(cfg.trainer.get("strategy", ""))
    many = int(cfg.trainer.get("devices", 1) or 1) > 1 or int(cfg.trainer.get("num_nodes", 1) or 1) > 1
    launcher = str(hc.launcher.get("_target_", ""))
    if hc.mode == RunMode.MULTIRUN and "ddp" in strategy and many and "BasicLauncher" in launcher:
        raise ValueError(
            "trainer=ddp with -m on the basic launcher: each DDP rank would re-run the whole sweep; "
            "run the jobs one at a time, or use a cluster launcher (hydra/launcher=slurm)"
        )


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    hc = HydraConfig.get()
    with one_line_errors("train.py"):
        check_multirun_ddp(cfg, hc)
        metrics, _ = train(cfg)
    return metrics.get(cfg.get("optimized_metric") or "val/psnr")


if __name__ == "__main__":
    main()
