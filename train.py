"""Train a surrogate: ``python train.py model=patchgan [experiment=cpu_small] [trainer=gpu]``.

Models: slice2d, patchgan, gan2d3d_sa (conf/model/). Checkpoints: checkpoints/<model>/.
Resume: ``python train.py model=patchgan ckpt_path=checkpoints/patchgan/last.ckpt``.
"""

import hydra
from omegaconf import DictConfig

from surrogates.training import train


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    metrics, _ = train(cfg)
    return metrics.get("val/psnr")


if __name__ == "__main__":
    main()
