"""A heteroscedastic member: a shipped 3D generator plus a head that predicts its own error.

The head reads the frozen generator's field (v / U, (B, 1, R, R, R)), the heading and speed,
and predicts the per-voxel log variance of that field's error, trained by Gaussian negative
log-likelihood (``torch.nn.functional.gaussian_nll_loss``) on the wake region, where the
planner's benefit lies, with a smaller weight elsewhere. The generator is never updated: the
mean is the shipped model's, the head learns only where it is wrong, the two-stage fit that
keeps a variance network from trading its mean away (Sluijterman et al., 2023).

The head's checkpoint holds only the head (about 0.1 MB) and names its generator by path and
sha256; the ensemble refuses it beside any other generator file. An ensemble member with a head
is planned on as two fields, mu - sigma and mu + sigma (v in m/s): their mean v^2 is mu^2 +
sigma^2, the Gaussian's expected v^2 per voxel, so ``expected_energy`` plans on the member's
expected cost; a path's energy on the two differs by 4 sum(c l mu sigma), so the spread of the
two is the path energy's standard deviation if the per-voxel errors move together along the
path (the split-conformal scale then fits the truth's coverage, ``docs/evaluation.md``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import nn

from ..config import plain

LOG_VAR_RANGE = (-18.0, 0.0)  # (v / U)^2: sigma from 1e-4 U to 1 U


def file_sha256(path: str | Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


class VarianceNet(nn.Module):
    """(B, 1, R, R, R) mean field v / U, speed (B,) m/s, angle (B,) deg -> (B, 1, R, R, R) log
    variance of its error, (v / U)^2. Dilated 3D convolutions over the field, three coordinate
    channels in [-1, 1] and the two conditions broadcast, run at 1/``stride`` of the resolution
    (the field average-pooled, the log variance upsampled trilinearly): an error's scale varies
    over several voxels, and a full-resolution head would cost more than the generator it
    describes. Receptive field: (1 + 2 sum dilations) x stride voxels."""

    def __init__(
        self, resolution: int = 64, width: int = 16, dilations: tuple[int, ...] = (1, 2, 4, 1), stride: int = 2
    ):
        super().__init__()
        self.resolution = int(resolution)
        self.stride = int(stride)
        layers: list[nn.Module] = []
        c_in = 6
        for d in dilations:
            layers += [nn.Conv3d(c_in, width, 3, padding=d, dilation=d), nn.SiLU()]
            c_in = width
        self.body = nn.Sequential(*layers)
        self.out = nn.Conv3d(width, 1, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.constant_(self.out.bias, -10.0)  # sigma 0.007 U at the start: the shipped models' wake RMSE

    def forward(self, mean: torch.Tensor, speed: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
        size = mean.shape[-3:]
        x = F.avg_pool3d(mean, self.stride) if self.stride > 1 else mean
        B, R = x.shape[0], x.shape[-1]
        axis = torch.linspace(-1.0, 1.0, R, device=x.device, dtype=x.dtype)
        grid = torch.stack(torch.meshgrid(axis, axis, axis, indexing="ij")).unsqueeze(0).expand(B, -1, -1, -1, -1)
        cond = (
            torch.stack([speed.to(x.dtype) / 10.0, angle.to(x.dtype) / 90.0], 1)
            .view(B, 2, 1, 1, 1)
            .expand(-1, -1, R, R, R)
        )
        log_var = self.out(self.body(torch.cat([x - 1.0, grid, cond], 1)))
        if self.stride > 1:
            log_var = F.interpolate(log_var, size=size, mode="trilinear", align_corners=False)
        return log_var.clamp(*LOG_VAR_RANGE)


class VarianceHeadModule(L.LightningModule):
    """Trains a :class:`VarianceNet` on a frozen 3D generator's error (``base``: a VolumeGAN
    checkpoint, loaded with ``weights_only``). Only the head is saved."""

    def __init__(
        self,
        base: str,
        resolution: int = 64,
        width: int = 16,
        dilations: tuple[int, ...] | list = (1, 2, 4, 1),
        stride: int = 2,
        lr: float = 1e-3,
        wake_radius_m: float = 10.0,
        outside_weight: float = 0.1,
        base_sha256: str | None = None,
        name: str = "variance_head",
        **_: Any,
    ):
        super().__init__()
        self.save_hyperparameters(
            plain(
                {
                    "base": str(base),
                    "resolution": resolution,
                    "width": width,
                    "dilations": list(dilations),
                    "stride": stride,
                    "lr": lr,
                    "wake_radius_m": wake_radius_m,
                    "outside_weight": outside_weight,
                    "base_sha256": base_sha256,
                    "name": name,
                }
            )
        )
        self.head = VarianceNet(resolution, width, tuple(dilations), stride)
        self._base: tuple = ()  # held outside the module tree: never saved, never trained

    def setup(self, stage: str) -> None:
        if stage in ("fit", "validate") and not self._base:
            raise RuntimeError(
                "variance_head: its frozen generator (model.base) is not loaded; train() loads it (attach_base)"
            )

    def attach_base(self, load_module) -> None:
        """Load the generator the head describes with ``load_module`` (surrogates.checkpoints.loading',
        given by train(): the loader's module table imports this class, so this file cannot
        import the loader); a file whose sha256 differs from the recorded one is refused."""
        path = self.hparams.base
        if not Path(path).is_file():
            raise FileNotFoundError(
                f"model.base={path}: the 3D generator checkpoint the variance head is trained on was not found"
            )
        sha = file_sha256(path)
        if self.hparams.base_sha256 and self.hparams.base_sha256 != sha:
            raise ValueError(
                f"model.base={path}: sha256 {sha[:16]}..., but this head was trained on "
                f"{self.hparams.base_sha256[:16]}...; "
                "a variance head describes one generator file only"
            )
        self.hparams.base_sha256 = sha
        module = load_module(path, expect="VolumeGAN", role="model.base")
        if int(module.hparams.resolution) != int(self.hparams.resolution):
            raise ValueError(
                f"model.base={path}: a {module.hparams.resolution}^3 generator, but "
                f"model.resolution={self.hparams.resolution}"
            )
        self.domain_m = float(module.hparams.get("domain_m", 155.0))
        net = module.inference_generator().eval()
        for p in net.parameters():
            p.requires_grad_(False)
        self._base = (net,)

    def forward(self, mean: torch.Tensor, speed: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
        return self.head(mean, speed, angle)

    @torch.no_grad()
    def base_mean(self, batch: dict) -> torch.Tensor:
        net = self._base[0].to(self.device)
        z = torch.zeros(batch["volume"].shape[0], net.latent_dim, device=self.device)
        return net(batch["horizontal"], batch["vertical"], batch["speed"], batch["angle"], z).float()

    def nll(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(weighted NLL, log variance, mean, wake mask) of a batch."""
        from .losses import wake_masks

        mean, real = self.base_mean(batch), batch["volume"].float()
        log_var = self(mean, batch["speed"], batch["angle"])
        per_voxel = F.gaussian_nll_loss(
            mean, real, log_var.exp(), full=True, eps=float(torch.exp(torch.tensor(LOG_VAR_RANGE[0]))), reduction="none"
        )
        wake = wake_masks(batch["angle"], real.shape[-1], self.hparams.wake_radius_m, self.domain_m)
        w = wake + self.hparams.outside_weight * (1.0 - wake)
        return (per_voxel * w).sum() / w.sum(), log_var, mean, wake

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss, *_ = self.nll(batch)
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"variance_head: Gaussian NLL is {loss.item()} at step {self.global_step}; stopping"
            )
        self.log("train/nll", loss, prog_bar=True, batch_size=batch["volume"].shape[0])
        return loss

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        loss, log_var, mean, wake = self.nll(batch)
        z = (batch["volume"].float() - mean).abs() / (0.5 * log_var).exp()
        inside = ((z <= 1.645).float() * wake).sum() / wake.sum().clamp_min(
            1.0
        )  # the 90 % interval's coverage in the wake
        n = batch["volume"].shape[0]
        self.log("val/nll", loss, prog_bar=True, batch_size=n)
        self.log("val/wake_coverage90", inside, batch_size=n)

    def configure_optimizers(self):
        return torch.optim.Adam(self.head.parameters(), lr=self.hparams.lr)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["module_class"] = type(self).__name__
        checkpoint["hyper_parameters"] = plain(dict(self.hparams))  # with the base's sha256, set when it loaded


@torch.no_grad()
def sigma_points(head: VarianceHeadModule, fields_ms: torch.Tensor, speed: float, angle: float) -> torch.Tensor:
    """(K, 1, R, R, R) fields in m/s at the head's resolution -> (2K, 1, R, R, R): mu - sigma and
    mu + sigma per field (clamped at 0 m/s), sigma = U exp(log_var / 2)."""
    K = fields_ms.shape[0]
    s = torch.full((K,), float(speed))
    a = torch.full((K,), float(angle))
    sigma = float(speed) * (0.5 * head(fields_ms.float() / float(speed), s, a)).exp()
    lo, hi = (fields_ms - sigma).clamp_min(0.0), fields_ms + sigma
    return torch.stack([lo, hi], 1).flatten(0, 1)
