"""The training losses as pure functions on (B, C, *spatial) tensors of v / U.

Every function works for 2D slices (B, C, H, W) and volumes (B, C, D, H, W).
"""

from __future__ import annotations


import numpy as np
import torch
import torch.nn.functional as F

from ..metrics import full_precision, gaussian_kernel1d, separable_filter, ssim
from .perceptual import PerceptualSliceLoss, find_vgg19_weights  # noqa: F401  (the perceptual terms live there)


# --- adversarial -------------------------------------------------------------------------------
def hinge_d(real_logits: torch.Tensor, fake_logits: torch.Tensor) -> torch.Tensor:
    """Discriminator hinge loss: mean relu(1 - D(real)) + mean relu(1 + D(fake))."""
    return F.relu(1.0 - real_logits).mean() + F.relu(1.0 + fake_logits).mean()


def hinge_g(fake_logits: torch.Tensor) -> torch.Tensor:
    """Generator hinge loss: -mean D(fake)."""
    return -fake_logits.mean()


def r1_penalty(real: torch.Tensor, real_logits: torch.Tensor, scaler=None) -> torch.Tensor:
    """R1 (Mescheder et al. 2018): mean over the batch of ||d mean D(real) / d real||^2.

    ``real_logits`` may be a map of patch logits (B, ...); R1 differentiates each sample's *mean*
    logit, the reduction :func:`hinge_d` uses, so ``r1_gamma`` means the same for a PatchGAN as
    for a single-logit critic. Differentiating the sum instead makes R1 (number of patches)^2
    times stronger relative to the hinge (4096x for 4^3 patches) and holds D flat.
    ``real`` must have ``requires_grad`` set before the discriminator saw it. ``scaler``: the
    16-mixed ``torch.amp.GradScaler``, if any.
    """
    per_sample = real_logits.flatten(1).mean(1) if real_logits.dim() > 1 else real_logits
    out = per_sample.float().sum()
    if scaler is not None and scaler.is_enabled():
        # fp16: take the input gradient of the scaled output, then unscale (PyTorch's AMP recipe
        # for gradient penalties), or small gradients underflow to zero in half precision
        (grad,) = torch.autograd.grad(scaler.scale(out), real, create_graph=True)
        grad = grad.float() / scaler.get_scale()
    else:
        (grad,) = torch.autograd.grad(out, real, create_graph=True)
    return grad.float().pow(2).flatten(1).sum(1).mean()


def discriminator_stats(real_logits: torch.Tensor, fake_logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(gap, accuracy): mean D(real) - mean D(fake), and the fraction of patch logits on the
    right side of zero (real > 0, fake < 0); 0.5 is chance."""
    r, f = real_logits.detach().float(), fake_logits.detach().float()
    gap = r.mean() - f.mean()
    acc = 0.5 * ((r > 0).float().mean() + (f < 0).float().mean())
    return gap, acc


# --- pixel losses --------------------------------------------------------------------------------
def mse(pred: torch.Tensor, target: torch.Tensor, under_weight: float = 0.0, over_weight: float = 0.0) -> torch.Tensor:
    """Mean squared error; voxels predicted slower than the truth count (1 + ``under_weight``)
    times, faster ones (1 + ``over_weight``) times (:func:`sided_weights`)."""
    if under_weight <= 0 and over_weight <= 0:
        return F.mse_loss(pred, target)
    return (sided_weights(pred, target, under_weight, over_weight) * (pred - target) ** 2).mean()


def sided_weights(
    pred: torch.Tensor, target: torch.Tensor, under_weight: float, over_weight: float = 0.0
) -> torch.Tensor:
    """1 + ``under_weight`` where ``pred`` < ``target``, 1 + ``over_weight`` where ``pred`` >
    ``target``, 1 where equal; same shape, no gradient.

    The planner's errors are not symmetric: a wake predicted too fast hides the slow water the
    energy-optimal path uses, a voxel predicted too slow invites the search through it. Measured
    on the grown 128^3 PatchGAN (docs/findings.md): weighting too-slow voxels (under_weight=3)
    pushed the wake too fast (74 % of wake voxels > 0.02 U too fast after 110 steps, against 31 %
    for the resized model) and cost 33 points of validation benefit.
    """
    slow = (pred.detach() < target).to(pred.dtype)
    fast = (pred.detach() > target).to(pred.dtype)
    return 1.0 + under_weight * slow + over_weight * fast


def gmse_weights(
    target: torch.Tensor,
    sigma: float = 1.0,
    gamma: float = 0.5,
    extra: torch.Tensor | None = None,
    extra_weight: float = 0.0,
    shear_share: float = 0.0,
    shear_threshold: float = 0.02,
) -> torch.Tensor:
    """Per-voxel GMSE weight map from the ground truth (no gradient flows through it).

    |grad target| by central finite differences along each spatial axis, Gaussian blurred
    (``sigma`` voxels), raised to ``gamma``, optionally multiplied by (1 + extra_weight x extra)
    for a region mask ``extra`` (same spatial shape, broadcastable), then normalised to mean 1
    per sample. With ``shear_share`` > 0, a sample whose :func:`shear_layer_mask` voxels hold
    less than that share of its total weight is reweighted (:func:`with_shear_share`) so that
    they hold exactly that share.
    """
    with torch.no_grad(), full_precision(target):
        t = target.float()
        dims = t.dim() - 2
        grads = torch.gradient(t, dim=tuple(range(2, 2 + dims)))
        g = torch.sqrt(sum(gi * gi for gi in grads))
        if sigma > 0:
            g = separable_filter(g, gaussian_kernel1d(sigma, device=g.device))
        w = (g + 1e-12) ** gamma
        if extra is not None and extra_weight > 0:
            w = w * (1.0 + extra_weight * extra.to(w.dtype))
        if shear_share > 0:
            w = with_shear_share(w, shear_layer_mask(t, shear_threshold), shear_share)
        w = w / w.flatten(1).mean(1).view(-1, *([1] * (w.dim() - 1)))
    return w.to(target.dtype)


def shear_layer_mask(target: torch.Tensor, threshold: float = 0.02) -> torch.Tensor:
    """Bool mask, same shape as ``target`` (v / U), of the voxels where the truth departs from the
    free stream by more than ``threshold``: |1 - v/U| > threshold, solid voxels (v = 0 in the
    data format) left out. On RANS this is the wake's shear layer and the hull's boundary layer:
    about 400 voxels of 128^3 at 0 deg, 6000 at 50 deg (datasets/rans_v1/rans_128.h5, U = 2 m/s)."""
    return ((1.0 - target).abs() > threshold) & (target > 0)


def with_shear_share(weights: torch.Tensor, region: torch.Tensor, share: float) -> torch.Tensor:
    """``weights`` (B, C, *spatial) rescaled per sample so that the voxels of ``region`` (bool,
    same shape) hold at least ``share`` (0 < share < 1) of the sample's total weight: a sample
    below it gets factor a inside and b outside, a x W_in = share x W and b x (W - W_in) =
    (1 - share) x W, which keeps its total W; a sample at or above it, or with an empty region,
    is unchanged.

    Why a share and not a fixed factor: the GMSE map (blurred gradient, 10 m wake cylinder x 5)
    puts 15 % of its weight on the |1 - v/U| > 0.02 voxels of a 0 deg RANS wake and 41 % at
    50 deg, and the RANS fine-tune recovers least of the benefit exactly where that share is
    lowest (docs/rans.md); a share is the same at every heading.
    """
    if not 0.0 < share < 1.0:
        raise ValueError(f"model.loss.shear_share={share!r}: expected a number in (0, 1), or 0 for off")
    r = region.to(weights.dtype)
    total = weights.flatten(1).sum(1)
    inside = (weights * r).flatten(1).sum(1)
    raise_it = (inside > 0) & (inside < share * total)
    a = torch.where(raise_it, share * total / inside.clamp_min(1e-30), torch.ones_like(total))
    b = torch.where(raise_it, (1.0 - share) * total / (total - inside).clamp_min(1e-30), torch.ones_like(total))
    shape = (-1,) + (1,) * (weights.dim() - 1)
    return weights * (a.view(shape) * r + b.view(shape) * (1.0 - r))


def gmse(
    pred: torch.Tensor, target: torch.Tensor, weights: torch.Tensor, under_weight: float = 0.0, over_weight: float = 0.0
) -> torch.Tensor:
    """Gradient-weighted MSE: mean of weights x (pred - target)^2, times :func:`sided_weights`
    when either side's weight is > 0."""
    if under_weight > 0 or over_weight > 0:
        weights = weights * sided_weights(pred, target, under_weight, over_weight)
    return (weights * (pred - target) ** 2).mean()


def ssim_loss(pred, target, data_range: float = 1.0, **kw) -> torch.Tensor:
    return 1.0 - ssim(pred, target, data_range, **kw)


# --- wake region -----------------------------------------------------------------------------------
_WAKE_GEOMETRY: dict = {}


def _wake_geometry(resolution: int, domain_m: float, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """Voxel centres relative to the stern (N, 3) and their distance to the hull axis segment
    (N,), float64 on ``device``: the angle-independent half of the wake region, kept per device."""
    key = (int(resolution), float(domain_m), str(device))
    if key not in _WAKE_GEOMETRY:
        from surrogates.data.geometry import Grid, HullGeometry

        hull = HullGeometry()
        p = Grid(int(resolution), (float(domain_m),) * 3).points().reshape(-1, 3)
        xa = np.clip(p[:, 0], hull.bow_x, hull.stern_x)
        r_hull = np.sqrt((p[:, 0] - xa) ** 2 + p[:, 1] ** 2 + p[:, 2] ** 2)
        rel = p - np.array([hull.stern_x, 0.0, 0.0])
        _WAKE_GEOMETRY[key] = (torch.from_numpy(rel).to(device), torch.from_numpy(r_hull).to(device))
    return _WAKE_GEOMETRY[key]


def wake_masks(
    angles: torch.Tensor, resolution: int, radius_m: float, domain_m: float = 155.0, dims: int = 3
) -> torch.Tensor:
    """(B, 1, R, R, R) float masks of the wake region for each angle (deg); 2D: the two planes.

    The rule of :func:`surrogates.data.regions.wake_region_mask`, computed on the angles' device
    from cached geometry: no host round trip per training step.
    """
    rel, r_hull = _wake_geometry(resolution, domain_m, angles.device)
    th = torch.deg2rad(angles.detach().to(torch.float64)).view(-1, 1)
    d = torch.stack([torch.cos(th), torch.sin(th), torch.zeros_like(th)], dim=-1)  # (B, 1, 3)
    s = (rel.unsqueeze(0) * d).sum(-1).clamp_min(0.0)  # (B, N)
    r_wake = torch.linalg.vector_norm(rel.unsqueeze(0) - s.unsqueeze(-1) * d, dim=-1)
    m = (torch.minimum(r_wake, r_hull.unsqueeze(0)) <= float(radius_m)).to(torch.float32)
    t = m.view(-1, 1, *(int(resolution),) * 3)
    if dims == 2:
        from surrogates.data.slices import axis_slices

        h, v = axis_slices(t)
        t = torch.cat([h, v], 1)
    return t
