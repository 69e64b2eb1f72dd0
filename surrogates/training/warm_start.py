"""Warm start: a new model begins from the weights of a checkpoint at another resolution.

Progressive growing (Karras et al. 2018) without the fade-in: every tensor whose name and shape
agree is copied, the rest keep their fresh initialisation. For the PatchGAN generator, 64^3 ->
128^3 carries over the projection, the FiLM embedding, the first four upsampling blocks and the
output head; the extra 64 -> 128 block, the cross-attention (it moves to R/4) and the slice
encoders' first layers start fresh. The averaged generator of the source, when it has one, is
the start for both the generator and its average (the weights that were evaluated). A grown
generator (``surrogates.networks.grown``) takes the whole source generator as its ``base``, so
before its first step it is the source model resized.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from ..checkpoints.loading import CheckpointError, check_kind, read_checkpoint
from .logs import RankedLogger

log = RankedLogger(__name__)

EMA_PREFIX = "ema.module."


@dataclass(frozen=True)
class WarmStart:
    """What :func:`warm_start` copied: tensor counts and parameter counts."""

    source: str
    copied_tensors: int
    fresh_tensors: int
    copied_parameters: int
    total_parameters: int
    from_average: bool

    def describe(self) -> str:
        share = 100.0 * self.copied_parameters / max(1, self.total_parameters)
        return (
            f"warm start from {self.source}{' (its averaged generator)' if self.from_average else ''}: "
            f"{self.copied_tensors} tensors ({share:.0f} % of the parameters) copied, {self.fresh_tensors} fresh"
        )


def source_tensors(state: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], bool]:
    """The source's tensors by target name; the averaged generator (``ema.module.*``) stands in
    for ``generator.*`` when present."""
    ema = {k[len(EMA_PREFIX) :]: v for k, v in state.items() if k.startswith(EMA_PREFIX)}
    out = {k: v for k, v in state.items() if not k.startswith("ema.")}
    if ema:
        for k, v in ema.items():
            out[f"generator.{k}"] = v
    return out, bool(ema)


def warm_start(model: nn.Module, path: str | Path) -> WarmStart:
    """Copy every tensor of checkpoint ``path`` whose name and shape match into ``model`` (in
    place; the model's average, if any, gets the generator's copy). Raises when nothing fits."""
    ckpt = read_checkpoint(path)
    state = ckpt.get("state_dict")
    if not isinstance(state, dict):
        raise CheckpointError(f"{path}: key 'state_dict' missing (init_from needs a training checkpoint)")
    check_kind(path, ckpt.get("module_class"), type(model).__name__, "init_from")
    theirs = ((ckpt.get("hyper_parameters") or {}).get("generator") or {}).get("_target_")
    ours = (getattr(model, "hparams", {}).get("generator") or {}).get("_target_")
    # a generator grown from another kind (surrogates.networks.grown) says so, and where its base sits
    gen = getattr(model, "generator", None)
    grown = f"generator.{gen.base_prefix}" if getattr(gen, "base_prefix", None) else None
    if theirs and ours and theirs != ours and getattr(gen, "grows_from", None) != theirs:
        raise CheckpointError(f"init_from={path}: its generator is {theirs}, this model's is {ours}")
    src, from_average = source_tensors(state)
    own = model.state_dict()
    targets = {}
    for k, v in own.items():
        key = f"generator.{k[len(EMA_PREFIX) :]}" if k.startswith(EMA_PREFIX) else k
        s = src.get(key)
        if s is None and grown and key.startswith(grown):  # the base is the source's whole generator
            s = src.get("generator." + key[len(grown) :])
        if s is not None and s.shape == v.shape and s.dtype == v.dtype:
            targets[k] = s
    if not any(k.startswith("generator.") for k in targets):
        raise CheckpointError(
            f"init_from={path}: no generator tensor matches this model's names and shapes (another architecture?)"
        )
    model.load_state_dict({**own, **targets}, strict=True)
    params = dict(model.named_parameters())
    copied = sum(p.numel() for k, p in params.items() if k in targets)
    result = WarmStart(
        str(path), len(targets), len(own) - len(targets), copied, sum(p.numel() for p in params.values()), from_average
    )
    log.info(result.describe())
    return result
