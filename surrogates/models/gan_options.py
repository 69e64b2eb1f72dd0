"""The GAN modules' options: the loss terms with their defaults, and the checks every option
passes before a model is built (each bad value named by its config key)."""

from __future__ import annotations

import math

DEFAULT_LOSS = {
    "adversarial": 1.0,
    "mse": 200.0,
    "gmse": 200.0,
    "ssim": 1.0,
    "perceptual": 0.0,
    "perceptual_backbone": "flow_encoder",  # or vgg19 (local weights only): surrogates/models/perceptual.py
    "flow_encoder": None,  # the flow encoder's checkpoint (model=fid_encoder) when the backbone is flow_encoder
    "perceptual_layers": None,  # weight of each encoder stage's feature distance; None: every stage, 1
    "gmse_sigma": 1.0,
    "gmse_gamma": 0.5,
    "wake_weight": 0.0,
    "under_weight": 0.0,
    "over_weight": 0.0,
    "wake_radius_m": 10.0,
    # the least share of the GMSE weight on the truth's shear layer (|1 - v/U| > shear_threshold);
    # 0: off (surrogates/models/losses.py, with_shear_share)
    "shear_share": 0.0,
    "shear_threshold": 0.02,
    "vgg_weights": None,
    # adversarial warm-up, in generator steps (batches): none for the first `adversarial_hold`,
    # then rising linearly to its weight over `adversarial_ramp` (SRGAN/ESRGAN pre-train the
    # generator on content losses before the adversarial term; docs/findings.md)
    "adversarial_hold": 0,
    "adversarial_ramp": 0,
}


def check_options(loss: dict, ema_decay, ema_rampup, ema_after_hold, r1_gamma, r1_every) -> dict:
    """``model.loss`` merged over :data:`DEFAULT_LOSS`, after checking it and the other options."""
    loss = {**DEFAULT_LOSS, **loss}
    unknown = set(loss) - set(DEFAULT_LOSS)
    if unknown:
        raise ValueError(f"model.loss: unknown term(s) {sorted(unknown)}; expected some of {sorted(DEFAULT_LOSS)}")
    for k in (
        "adversarial",
        "mse",
        "gmse",
        "ssim",
        "perceptual",
        "wake_weight",
        "under_weight",
        "over_weight",
        "gmse_sigma",
        "gmse_gamma",
        "wake_radius_m",
        "adversarial_hold",
        "adversarial_ramp",
        "shear_share",
        "shear_threshold",
    ):
        v = loss[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"model.loss.{k}={v!r}: expected a finite number >= 0")
    if ema_decay is not None and not (isinstance(ema_decay, (int, float)) and 0 < ema_decay < 1):
        raise ValueError(
            f"model.ema_decay={ema_decay!r}: expected a number in (0, 1), e.g. 0.993, or null for no averaging"
        )
    if ema_rampup is not None and not (isinstance(ema_rampup, (int, float)) and ema_rampup > 0):
        raise ValueError(
            f"model.ema_rampup={ema_rampup!r}: expected a positive number (half-life at most this x steps), or null"
        )
    if not isinstance(ema_after_hold, bool):
        raise ValueError(f"model.ema_after_hold={ema_after_hold!r}: expected true or false")
    for k, v in (("r1_gamma", r1_gamma), ("r1_every", r1_every)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0 or (k == "r1_every" and v < 1):
            raise ValueError(
                f"model.{k}={v!r}: expected {'a whole number >= 1' if k == 'r1_every' else 'a number >= 0'}"
            )
    if not 0 <= loss["shear_share"] < 1:
        raise ValueError(f"model.loss.shear_share={loss['shear_share']!r}: expected a number in [0, 1) (0: off)")
    if not 0 < loss["shear_threshold"] < 1:
        raise ValueError(
            f"model.loss.shear_threshold={loss['shear_threshold']!r}: expected a number in (0, 1), in units of U"
        )
    if loss["perceptual_backbone"] not in ("flow_encoder", "vgg19"):
        raise ValueError(
            f"model.loss.perceptual_backbone={loss['perceptual_backbone']!r}: expected flow_encoder or vgg19"
        )
    return loss
