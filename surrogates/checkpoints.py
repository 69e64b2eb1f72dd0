"""Load checkpoints without unpickling arbitrary objects.

``torch.load(weights_only=True)`` admits only tensors and plain containers; the module class is
chosen from a fixed table by name, and its networks are rebuilt from the checkpoint's own
hyperparameters through :func:`surrogates.config.instantiate_safe` (our classes only).
"""

from __future__ import annotations

from pathlib import Path

import torch


def module_classes() -> dict:
    from .modules import SliceGAN, VolumeGAN

    table = {"SliceGAN": SliceGAN, "VolumeGAN": VolumeGAN}
    from .fid_encoder import FIDEncoderModule
    from .path_nn import PathNNModule

    table["FIDEncoderModule"] = FIDEncoderModule
    table["PathNNModule"] = PathNNModule
    return table


class CheckpointError(ValueError):
    pass


def read_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # the unpickler refuses anything but tensors and containers
        raise CheckpointError(f"{path}: not loadable with weights_only=True ({type(exc).__name__}: {exc})") from exc


def load_module(path: str | Path, eval_mode: bool = True):
    """Rebuild a LightningModule from a checkpoint alone (hyperparameters + weights, strict)."""
    ckpt = read_checkpoint(path)
    name = ckpt.get("module_class")
    table = module_classes()
    if name not in table:
        raise CheckpointError(f"{path}: key 'module_class': expected one of {sorted(table)}, got {name!r}")
    hp = ckpt.get("hyper_parameters")
    if not isinstance(hp, dict):
        raise CheckpointError(f"{path}: key 'hyper_parameters' missing")
    module = table[name](**hp)
    module.load_state_dict(ckpt["state_dict"], strict=True)
    if eval_mode:
        module.eval()
    return module


def export_weights(src: str | Path, dst: str | Path) -> Path:
    """Write a weights-only copy of a training checkpoint (no optimiser or loop state).

    Keeps the module class, hyperparameters, state_dict and the counters a model card quotes.
    """
    ckpt = read_checkpoint(src)
    keys = ("module_class", "hyper_parameters", "datamodule_hyper_parameters", "state_dict", "epoch", "global_step", "batches_seen", "perceptual_active")
    keep = {k: ckpt[k] for k in keys if k in ckpt}
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_suffix(dst.suffix + ".tmp")
    torch.save(keep, tmp)
    tmp.replace(dst)
    return dst
