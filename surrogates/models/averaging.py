"""Generator weight averaging: the per-step update ``torch.optim.swa_utils.AveragedModel`` applies
(docs/findings.md: averaging removes the epoch-to-epoch swing of the energy benefit)."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.optim.swa_utils import AveragedModel


def ema_multi_avg_fn(decay: float, rampup: float | None, start: int = 0):
    """Exponential moving average of the generator's weights with a ramped horizon.

    Per optimiser step the average moves towards the weights by ``1 - beta``. With ``rampup``
    set, the half-life (in steps) is min(that of ``decay``, ``rampup`` x steps averaged so far), as
    StyleGAN's ``ema_rampup`` does: early, still-random weights do not linger in a short run.
    ``start`` (steps): until then the average is the weights themselves, and the steps so far are
    counted from it (``ema_after_hold``: the average covers the adversarial phase only, where the
    swing it removes is; averaging the content-only warm-up made the averaged generator lag the
    raw one by 12-17 points of energy benefit at epochs 1-2, docs/findings.md).
    ``beta`` stays a tensor on the parameters' device (no host sync per step).
    """
    half_life = math.log(0.5) / math.log(decay)

    @torch.no_grad()
    def update(ema_params, params, num_averaged):
        age = num_averaged.to(torch.float32) - start
        if rampup:
            h = torch.clamp(age * rampup, min=1e-8, max=half_life)
            beta = torch.pow(0.5, 1.0 / h)
        else:
            beta = torch.where(age > 0, torch.tensor(decay), torch.tensor(0.0))
        w = (1.0 - beta).to(ema_params[0].device)
        for e, p in zip(ema_params, params):
            e.lerp_(p.to(e.dtype), w.to(e.dtype))

    return update


def averaged_copy(net: nn.Module, decay: float | None, rampup: float | None, start: int = 0) -> AveragedModel | None:
    """The averaged copy of ``net`` that :func:`ema_multi_avg_fn` updates, or None without ``decay``.
    Its weights take no gradients: they are updated in place, never by an optimiser (nor DDP)."""
    if not decay:
        return None
    ema = AveragedModel(net, multi_avg_fn=ema_multi_avg_fn(decay, rampup, start))
    ema.requires_grad_(False)
    return ema
