"""Train a surrogate: ``python train.py model=patchgan [experiment=cpu_small] [trainer=gpu]``.

Models: slice2d, patchgan, gan2d3d_sa (conf/model/). Checkpoints: the run's folder,
outputs/train/<model>/<run id>/checkpoints/; ship one with ``python -m surrogates.checkpoints export``.
Resume: ``python train.py model=patchgan ckpt_path=outputs/train/patchgan/<run id>/checkpoints/last.ckpt``
(``last.ckpt`` is rewritten every 5 minutes and on SIGTERM). Bad input ends with one line naming
the option or file (``WAKEPLAN_TRACEBACK=1`` for the traceback).
"""

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

from surrogates.cli import one_line_errors
from surrogates.training import train


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    # Hydra's own run folder: one per multirun job, and the one Lightning hands to DDP ranks
    with open_dict(cfg):
        cfg.paths.output_dir = HydraConfig.get().runtime.output_dir
    with one_line_errors("train.py"):
        metrics, _ = train(cfg)
    return metrics.get(cfg.get("optimized_metric") or "val/psnr")


if __name__ == "__main__":
    main()
