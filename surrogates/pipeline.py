"""The hierarchical inference pipeline (paper section 5):

(U, theta) -> slice model -> horizontal and vertical planes -> 3D generator -> volume (v / U)
-> times U -> m/s -> trilinear resize to the planning grid.

3D models are trained on true slices and, here, fed the slice model's slices, as in the paper.
The latent is zero (the generator's mode), so a prediction is deterministic.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from .checkpoints import load_module


@dataclass
class Prediction:
    """velocity: (R, R, R) float32 m/s, >= 0; seconds of each stage (wall, synchronised on GPU)."""

    velocity: np.ndarray
    slice_seconds: float
    volume_seconds: float
    resize_seconds: float

    @property
    def total_seconds(self) -> float:
        return self.slice_seconds + self.volume_seconds + self.resize_seconds


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class SurrogatePipeline:
    """Slice model + 3D generator loaded once; call :meth:`predict` per condition."""

    def __init__(self, slice_ckpt: str | Path, volume_ckpt: str | Path, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        self.slice_module = _cached_module(str(slice_ckpt))
        self.volume_module = _cached_module(str(volume_ckpt))
        if type(self.slice_module).__name__ != "SliceGAN":
            raise ValueError(f"{slice_ckpt}: expected a slice-model checkpoint, got {type(self.slice_module).__name__}")
        if type(self.volume_module).__name__ != "VolumeGAN":
            raise ValueError(f"{volume_ckpt}: expected a 3D-model checkpoint, got {type(self.volume_module).__name__}")
        self.slice_net = self.slice_module.inference_generator().to(self.device).eval()
        self.volume_net = self.volume_module.inference_generator().to(self.device).eval()
        self.resolution = int(self.volume_net.resolution)
        self.name = self.volume_module.hparams.name

    @torch.no_grad()
    def predict(self, speed: float, angle: float, resolution: int | None = None) -> Prediction:
        dev = self.device
        s = torch.tensor([float(speed)], device=dev)
        a = torch.tensor([float(angle)], device=dev)
        _sync(dev)
        t0 = time.perf_counter()
        planes = self.slice_net(s, a, torch.zeros(1, self.slice_net.latent_dim, device=dev))
        if planes.shape[-1] != self.resolution:
            planes = F.interpolate(planes, size=(self.resolution,) * 2, mode="bilinear", align_corners=False)
        _sync(dev)
        t1 = time.perf_counter()
        vol = self.volume_net(planes[:, :1], planes[:, 1:], s, a, torch.zeros(1, self.volume_net.latent_dim, device=dev))
        vol = (vol * float(speed)).clamp_min(0.0)
        _sync(dev)
        t2 = time.perf_counter()
        if resolution is not None and int(resolution) != vol.shape[-1]:
            vol = F.interpolate(vol, size=(int(resolution),) * 3, mode="trilinear", align_corners=False)
        out = vol[0, 0].float().cpu().numpy()
        t3 = time.perf_counter()
        return Prediction(out, t1 - t0, t2 - t1, t3 - t2)


@functools.lru_cache(maxsize=16)
def _cached_module(path: str):
    return load_module(path)


def predict(speed: float, angle: float, slice_ckpt: str | Path, volume_ckpt: str | Path, resolution: int | None = None, device: str = "cpu") -> Prediction:
    """One condition through the full pipeline: velocity (R, R, R) float32 m/s plus its timing."""
    return SurrogatePipeline(slice_ckpt, volume_ckpt, device).predict(speed, angle, resolution)
