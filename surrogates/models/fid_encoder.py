"""A small 3D autoencoder whose encoder defines the Frechet distance's feature space.

The paper's FID uses Inception weights that are not shipped; docs/evaluation.md asks instead for an
encoder trained on the dataset's own fields: ``python train.py model=fid_encoder``. The
encoder maps a volume (B, 1, R, R, R) of v / U to ``num_features`` features; ``FIDFeatures``
wraps it for ``torchmetrics.image.FrechetInceptionDistance(feature=...)``.
"""

from __future__ import annotations

from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import nn

from ..config import plain
from ..cpu_kernels.install import install_cpu_kernels
from ..networks.blocks import groups_for


class VolumeEncoder(nn.Module):
    def __init__(self, resolution: int = 64, width: int = 8, max_width: int = 64, num_features: int = 32):
        super().__init__()
        self.resolution = resolution
        layers: list[nn.Module] = []
        c_in, c, r = 1, width, resolution
        while r > 4:
            layers += [nn.Conv3d(c_in, c, 4, stride=2, padding=1), nn.GroupNorm(groups_for(c), c), nn.SiLU()]
            c_in, c, r = c, min(max_width, c * 2), r // 2
        self.net = nn.Sequential(*layers)
        self.channels = c_in
        self.fc = nn.Linear(c_in * 64, num_features)
        self.num_features = num_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.net(x - 1.0).flatten(1))


class VolumeDecoder(nn.Module):
    def __init__(self, resolution: int, channels: int, num_features: int, min_width: int = 8):
        super().__init__()
        self.channels = channels
        self.fc = nn.Linear(num_features, channels * 64)
        layers: list[nn.Module] = []
        c, r = channels, 4
        while r < resolution:
            c2 = max(min_width, c // 2)
            layers += [
                nn.Upsample(scale_factor=2, mode="nearest"),
                nn.Conv3d(c, c2, 3, padding=1),
                nn.GroupNorm(groups_for(c2), c2),
                nn.SiLU(),
            ]
            c, r = c2, r * 2
        layers.append(nn.Conv3d(c, 1, 3, padding=1))
        self.net = nn.Sequential(*layers)

    def forward(self, f: torch.Tensor) -> torch.Tensor:
        return 1.0 + self.net(self.fc(f).view(f.shape[0], self.channels, 4, 4, 4))


class FIDEncoderModule(L.LightningModule):
    """Autoencoder trained by reconstruction MSE on the training fields (v / U)."""

    def __init__(
        self,
        resolution: int = 64,
        width: int = 8,
        max_width: int = 64,
        num_features: int = 32,
        lr: float = 1e-3,
        name: str = "fid_encoder",
        **_: Any,
    ):
        super().__init__()
        self.save_hyperparameters(
            plain(
                {
                    "resolution": resolution,
                    "width": width,
                    "max_width": max_width,
                    "num_features": num_features,
                    "lr": lr,
                    "name": name,
                }
            )
        )
        self.encoder = VolumeEncoder(resolution, width, max_width, num_features)
        self.decoder = VolumeDecoder(resolution, self.encoder.channels, num_features)
        install_cpu_kernels(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(x))

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss = F.mse_loss(self(batch["volume"]), batch["volume"])
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"fid_encoder: reconstruction loss is {loss.item()} at step {self.global_step}; stopping"
            )
        self.log("train/recon_mse", loss, prog_bar=True, batch_size=batch["volume"].shape[0])
        return loss

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        self.log(
            "val/recon_mse",
            F.mse_loss(self(batch["volume"]), batch["volume"]),
            prog_bar=True,
            batch_size=batch["volume"].shape[0],
            sync_dist=True,
        )

    def configure_optimizers(self):
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["module_class"] = type(self).__name__


class FIDFeatures(nn.Module):
    """Feature extractor for torchmetrics' FID: (N, 1, R, R, R) v / U -> (N, num_features)."""

    def __init__(self, encoder: VolumeEncoder):
        super().__init__()
        self.encoder = encoder.eval()
        self.num_features = encoder.num_features

    @torch.no_grad()
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        R = self.encoder.resolution
        if x.shape[-1] != R:
            x = F.interpolate(x, size=(R,) * 3, mode="trilinear", align_corners=False)
        return self.encoder(x.float())
