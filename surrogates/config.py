"""Config helpers: plain containers for hyperparameters, and instantiation limited to our code.

A checkpoint's hyperparameters name the networks and optimisers by ``_target_``; instantiating
an arbitrary dotted path from a file would run whatever it names, so only these prefixes pass.
"""

from __future__ import annotations

from typing import Any

ALLOWED_TARGETS = ("surrogates.", "torch.optim.")


def plain(cfg: Any) -> Any:
    """OmegaConf containers -> dicts and lists (safe to store in a weights_only checkpoint)."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(cfg, (DictConfig, ListConfig)):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    if isinstance(cfg, dict):
        return {k: plain(v) for k, v in cfg.items()}
    if isinstance(cfg, (list, tuple)):
        return [plain(v) for v in cfg]
    return cfg


def instantiate_safe(cfg: dict, partial: bool = False, **kwargs):
    """``hydra.utils.instantiate`` for a config whose ``_target_`` is one of ours or torch.optim."""
    from hydra.utils import instantiate

    cfg = dict(plain(cfg))
    target = cfg.get("_target_")
    if not isinstance(target, str) or not target.startswith(ALLOWED_TARGETS):
        raise ValueError(f"_target_: expected a class under {ALLOWED_TARGETS}, got {target!r}")
    if partial:
        cfg["_partial_"] = True
    return instantiate(cfg, **kwargs)
