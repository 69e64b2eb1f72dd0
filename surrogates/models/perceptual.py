"""Perceptual losses: feature distances in a frozen network, with two backbones.

* ``flow_encoder``: the encoder of a flow-field autoencoder trained by this project
  (``python train.py model=fid_encoder``, the feature space of the Frechet distance). Trained on
  the dataset's training conditions only, loaded with ``weights_only``, frozen; the distance is
  the weighted mean absolute difference of the activations after each of its downsampling stages,
  on the 3D volumes (and on the two planes of a slice model's output, as thin volumes). Recorded by
  the encoder file's sha256 in the checkpoint and the model card.
* ``vgg19``: ImageNet VGG-19 features of cross-sectional slices, only with local weights (a file
  or the torch hub cache; nothing is downloaded): without them the term is off with one warning,
  and the run records that it was off.

``model.loss.perceptual_backbone`` chooses; a missing flow encoder is an error naming the file
when training starts, never a silent zero. Neither backbone's weights enter the surrogate's
checkpoint, and evaluating a trained checkpoint never needs them.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

BACKBONES = ("flow_encoder", "vgg19")


VGG19_FILE = "vgg19-dcbb9e9d.pth"


def find_vgg19_weights(path: str | None = None) -> Path | None:
    """A local VGG-19 weights file: ``path`` if given, else the torch hub cache; never downloads."""
    if path:
        p = Path(os.path.expanduser(path))
        return p if p.is_file() else None
    p = Path(torch.hub.get_dir()) / "checkpoints" / VGG19_FILE
    return p if p.is_file() else None


class PerceptualSliceLoss(nn.Module):
    """VGG-19 feature distance on cross-sectional slices of a volume (or on 2D slices).

    Weights come only from a local file (``weights_path``) or the torch hub cache. Without them
    the loss is off: ``active`` is False, one warning says why, and ``forward`` returns 0.
    """

    def __init__(self, weights_path: str | None = None, layers: tuple[int, ...] = (3, 8, 17, 26), n_slices: int = 3):
        super().__init__()
        self.n_slices = n_slices
        self.layers = tuple(layers)
        found = find_vgg19_weights(weights_path)
        self.active = found is not None
        self.reason = (
            None
            if self.active
            else "VGG-19 weights not found "
            f"({weights_path or Path(torch.hub.get_dir()) / 'checkpoints' / VGG19_FILE}); "
            "perceptual loss off"
        )
        if not self.active:
            warnings.warn(self.reason, stacklevel=2)
            self.features = None
            return
        from torchvision.models import vgg19

        net = vgg19()
        net.load_state_dict(torch.load(found, map_location="cpu", weights_only=True))
        self.features = net.features[: max(self.layers) + 1].eval()
        for p in self.features.parameters():
            p.requires_grad_(False)
        self.register_buffer("mean", torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1))

    def _slices(self, v: torch.Tensor) -> torch.Tensor:
        if v.dim() == 4:
            return v.flatten(0, 1).unsqueeze(1)
        D, H, W = v.shape[2:]
        out = [v[:, :, D // 2], v[:, :, :, H // 2], v[:, :, :, :, W // 2]]
        return torch.cat(out, 0)

    def prepare(self, load_module=None) -> None:
        """Nothing to load late: the weights were read (or found missing) at construction."""

    def describe(self) -> dict:
        return {"backbone": "vgg19", "active": self.active, "reason": self.reason}

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if not self.active:
            return pred.new_zeros(())
        a = (self._slices(pred).float().repeat(1, 3, 1, 1) - self.mean) / self.std
        b = (self._slices(target).float().repeat(1, 3, 1, 1) - self.mean) / self.std
        loss = a.new_zeros(())
        for i, layer in enumerate(self.features):
            a, b = layer(a), layer(b)
            if i in self.layers:
                loss = loss + F.l1_loss(a, b)
        return loss


class FlowFeatureLoss(nn.Module):
    """Feature distance in a frozen flow encoder (see the module): sum over stages of
    ``layer_weights[i]`` x mean |phi_i(pred) - phi_i(target)|, inputs (B, 1, D, H, W) of v / U
    (2D (B, C, H, W) planes are each taken as a thin volume), resized to the encoder's
    grid). The encoder is loaded by :meth:`prepare` (when training starts) or on first use, and kept
    outside the module's state: it never enters a surrogate's checkpoint."""

    def __init__(self, encoder_ckpt: str | None, layer_weights=None):
        super().__init__()
        self.path = None if encoder_ckpt is None else str(encoder_ckpt)
        weights = None if layer_weights is None else [float(w) for w in layer_weights]
        if weights is not None and (not weights or any(w < 0 for w in weights) or not any(w > 0 for w in weights)):
            raise ValueError(
                f"model.loss.perceptual_layers={list(layer_weights)!r}: expected non-negative "
                "weights, one per encoder stage, not all 0"
            )
        self.layer_weights = weights  # None: every stage, weight 1
        self._encoder: tuple = ()
        self.sha256: str | None = None
        self.conditions: dict | None = (
            None  # the encoder's conditions record, set by train(): checked against the run's split
        )
        self.active = True  # a missing encoder is an error, never a silent zero
        self.reason = None

    def prepare(self, load_module=None) -> None:
        """Load and freeze the encoder with ``load_module`` (``surrogates.checkpoints.loading.load_module``:
        weights_only, the kind checked; ``surrogates.training.fit.train`` passes it when training
        starts); FileNotFoundError (one line) when the file is missing."""
        if self._encoder:
            return
        if not self.path or not Path(self.path).is_file():
            raise FileNotFoundError(
                f"model.loss.flow_encoder={self.path}: no flow encoder there; train one on this "
                "dataset's training conditions "
                "(python train.py model=fid_encoder data.path=<the same file>) or set model.loss.perceptual=0"
            )
        if load_module is None:
            raise RuntimeError(
                "FlowFeatureLoss.prepare(load_module) must load the encoder before the loss is used (train() does)"
            )
        enc = load_module(self.path, expect="FIDEncoderModule", role="model.loss.flow_encoder").encoder.eval()
        for p in enc.parameters():
            p.requires_grad_(False)
        stages = sum(isinstance(m, nn.SiLU) for m in enc.net)
        if self.layer_weights is None:
            self.layer_weights = [1.0] * stages
        if len(self.layer_weights) > stages:
            raise ValueError(
                f"model.loss.perceptual_layers: {len(self.layer_weights)} weights, but the "
                f"encoder {self.path} has {stages} stages"
            )
        with open(self.path, "rb") as fh:
            self.sha256 = hashlib.sha256(fh.read()).hexdigest()
        self._encoder = (enc,)

    def features(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The activations after each downsampling stage, (B, C_i, R_i, R_i, R_i)."""
        self.prepare()
        enc = self._encoder[0].to(x.device)
        R = enc.resolution
        if x.dim() == 4:  # planes (B, C, H, W): each a thin volume
            x = x.flatten(0, 1)[:, None, None].expand(-1, -1, 4, -1, -1)
        if tuple(x.shape[-3:]) != (R, R, R):
            x = F.interpolate(x, size=(R, R, R), mode="trilinear", align_corners=False)
        out, h = [], x.float() - 1.0
        for m in enc.net:
            h = m(h)
            if isinstance(m, nn.SiLU):
                out.append(h)
        return out[: len(self.layer_weights)]

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        self.prepare()
        with torch.autocast(pred.device.type, enabled=False):
            fa, fb = self.features(pred), self.features(target)
            return sum(w * (a - b).abs().mean() for w, a, b in zip(self.layer_weights, fa, fb) if w > 0)

    def describe(self) -> dict:
        return {"backbone": "flow_encoder", "file": self.path, "sha256": self.sha256, "active": bool(self._encoder)}


def check_encoder_conditions(encoder_path: str, encoder_record: dict, run_record: dict) -> None:
    """Refuse a flow encoder that would leak this run's held-out conditions into its loss: it must
    come from the same data source (a synthetic-trained encoder on RANS fields measures the wrong
    physics) and none of the conditions it trained or validated on may be a test condition of this
    run. Records are :func:`surrogates.checkpoints.loading.checkpoint_conditions` dicts."""
    if encoder_record.get("source") != run_record.get("source"):
        raise ValueError(
            f"model.loss.flow_encoder={encoder_path}: trained on source {encoder_record.get('source')!r}, "
            f"expected this run's data source {run_record.get('source')!r}; train one on these training conditions "
            "(python train.py model=fid_encoder data.path=<the same file> [data.split_file=<the same split>])"
        )
    key = lambda c: (round(float(c[0]), 3), round(float(c[1]), 3))  # noqa: E731
    seen = {key(c) for c in list(encoder_record.get("train", [])) + list(encoder_record.get("val", []))}
    leaked = sorted(seen & {key(c) for c in run_record.get("test", [])})
    if leaked:
        raise ValueError(
            f"model.loss.flow_encoder={encoder_path}: the encoder trained or validated on {len(leaked)} of this run's "
            f"held-out conditions (speed m/s, angle deg), e.g. {leaked[:3]}; expected none: "
            "retrain it on this run's split"
        )


def build_perceptual(loss: dict) -> nn.Module:
    """The perceptual term a ``model.loss`` config asks for (its weight > 0)."""
    backbone = loss.get("perceptual_backbone", "flow_encoder")
    if backbone == "flow_encoder":
        return FlowFeatureLoss(loss.get("flow_encoder"), loss.get("perceptual_layers"))
    if backbone == "vgg19":
        return PerceptualSliceLoss(loss.get("vgg_weights"))
    raise ValueError(f"model.loss.perceptual_backbone={backbone!r}: expected one of {list(BACKBONES)}")
