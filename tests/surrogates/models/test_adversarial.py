"""The default discriminator must be able to tell a visibly wrong generator from the data.

Before R1 was reduced like the hinge (per-sample mean logit), R1 was 4096x too strong for the
4^3 PatchGAN logit map and held D at zero logits: gap ~3e-4, accuracy 50 %.
"""

import lightning as L
import pytest

import torch
from hydra.utils import instantiate
from torch import nn

from tests.hydra_utils import compose_cfg

pytestmark = pytest.mark.slow  # minutes on a 2-core CPU: runs in CI (make test), not in -m "not slow"


class FreestreamGenerator(nn.Module):
    """A frozen, visibly wrong G: the free stream (v / U = 1) everywhere, no hull, no wake."""

    latent_dim = 128

    def __init__(self, resolution: int):
        super().__init__()
        self.resolution = resolution
        self.dummy = nn.Parameter(torch.zeros(()))  # keeps the G step well defined; never moves

    def forward(self, horizontal, vertical, speed, angle, z=None):
        R = self.resolution
        return torch.ones(horizontal.shape[0], 1, R, R, R) + 0.0 * self.dummy


class Recorder(L.Callback):
    def __init__(self):
        self.gap, self.acc = [], []

    def on_train_batch_end(self, trainer, module, outputs, batch, batch_idx):
        m = trainer.callback_metrics
        self.gap.append(float(m["train/d_gap_step"]))
        self.acc.append(float(m["train/d_acc_step"]))


@pytest.mark.parametrize("model", ["patchgan", "gan2d3d_sa"])
def test_default_discriminator_separates_a_wrong_generator(small_dataset, tmp_path, model):
    cfg = compose_cfg(
        overrides=[
            f"model={model}",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            "data.batch_size=2",
            f"paths.root_dir={tmp_path}",
        ]
    )
    L.seed_everything(0)
    module = instantiate(cfg.model)
    module.generator = FreestreamGenerator(32)
    dm = instantiate(cfg.data)
    rec = Recorder()
    trainer = L.Trainer(
        max_epochs=100,
        max_steps=2 * 60,
        limit_val_batches=0,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        accelerator="cpu",
        callbacks=[rec],
    )
    trainer.fit(module, datamodule=dm)
    assert len(rec.gap) == 60
    gap, acc = sum(rec.gap[-10:]) / 10, sum(rec.acc[-10:]) / 10
    assert gap > 0.25 and acc > 0.55, f"{model}: D gap {gap:.3g}, accuracy {acc:.3f} after 60 steps (chance: 0, 0.5)"
