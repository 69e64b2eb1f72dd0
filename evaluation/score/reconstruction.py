"""Reconstruction scores of a predicted field against the truth (docs/evaluation.md).

Pure functions on (R, R, R) arrays of v / U. MSE and PSNR come from torchmetrics; SSIM is torchmetrics'
definition (11-tap Gaussian window, sigma 1.5, reflect padding, mean over every voxel) computed by
``surrogates.metrics.ssim_map``: separable, and with the moments taken about the mean so that fp32 matches the
float64 value within 1e-4 (torchmetrics' own fp32 3D SSIM cancels to a 3e-3 error on fields near 1, and takes
3.1 s at 128^3 against 0.05 s for the fused CPU path here). Each score is reported over the whole traversable
volume and over the wake region (``surrogates.data.regions``), because global scores hide wake-core errors.
The Frechet distance needs many conditions: features are computed per condition (:func:`fid_feature_vectors`)
and combined by :func:`frechet_distance`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torchmetrics.functional import mean_squared_error
from torchmetrics.functional.image import peak_signal_noise_ratio

from surrogates.metrics import ssim_map

LPIPS_BACKBONE_FILES = {
    "alex": "alexnet-owt-7be5be79.pth",
    "vgg": "vgg16-397923af.pth",
    "squeeze": "squeezenet1_1-b8a52dc0.pth",
}


@dataclass(frozen=True)
class FieldScores:
    """Per-condition scores (v / U units): whole traversable volume and wake region."""

    mse: float
    psnr: float
    ssim: float
    wake_mse: float
    wake_psnr: float
    wake_ssim: float


@torch.no_grad()
def field_scores(
    pred: np.ndarray,
    truth: np.ndarray,
    solid: np.ndarray,
    wake: np.ndarray,
    data_range: float = 1.0,
    device: str = "cpu",
) -> FieldScores:
    """pred, truth: (R, R, R) v / U; solid, wake: (R, R, R) bool masks; computed on ``device``
    (a GPU gives the same scores to fp32 rounding, TF32 kept off by the evaluation)."""
    dev = torch.device(device)
    p = torch.from_numpy(np.asarray(pred, np.float32))[None, None].to(dev)
    t = torch.from_numpy(np.asarray(truth, np.float32))[None, None].to(dev)
    free_np = ~np.asarray(solid, bool)
    free = torch.from_numpy(free_np).to(dev)
    # Hull voxels carry no prediction target; give both fields the truth there.
    p = torch.where(free, p, t)
    # gathered through flat indices: masked_select (and boolean indexing, 4x slower still) scans
    # the mask once per call; five gathers at 128^3 took 84 ms against 15 ms here (AMD EPYC)
    at_free = torch.from_numpy(np.flatnonzero(free_np)).to(dev)
    at_wake = torch.from_numpy(np.flatnonzero(np.asarray(wake, bool) & free_np)).to(dev)

    def gather(x, at):
        return x.reshape(-1).index_select(0, at)

    pf, tf = gather(p, at_free), gather(t, at_free)
    mse = float(mean_squared_error(pf, tf))
    psnr = float(peak_signal_noise_ratio(pf, tf, data_range=data_range))
    smap = ssim_map(p, t, data_range=data_range)
    if at_wake.numel():
        pw, tw = gather(p, at_wake), gather(t, at_wake)
        wmse, wpsnr, wssim = (
            float(mean_squared_error(pw, tw)),
            float(peak_signal_noise_ratio(pw, tw, data_range=data_range)),
            float(gather(smap, at_wake).mean()),
        )
    else:
        wmse = wpsnr = wssim = float("nan")
    return FieldScores(mse, psnr, float(smap.mean()), wmse, wpsnr, wssim)


def lpips_availability(net: str = "alex") -> tuple[bool, str]:
    """Whether LPIPS can run offline: its backbone weights must be in the local torch hub cache."""
    try:
        import lpips  # noqa: F401
    except ImportError as exc:  # pragma: no cover
        return False, f"lpips not importable: {exc}"
    f = Path(torch.hub.get_dir()) / "checkpoints" / LPIPS_BACKBONE_FILES[net]
    if not f.is_file():
        return False, f"LPIPS {net} backbone weights not in the local torch hub cache ({f}); not downloaded"
    return True, str(f)


def mid_slices(v: torch.Tensor) -> torch.Tensor:
    """(N, 1, R, R, R) -> (3N, 1, R, R): the three orthogonal mid-planes."""
    D, H, W = v.shape[2:]
    return torch.cat([v[:, :, D // 2], v[:, :, :, H // 2], v[:, :, :, :, W // 2]], 0)


def masked_pair(
    pred: np.ndarray, truth: np.ndarray, solid: np.ndarray, wake: np.ndarray, device: str = "cpu"
) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
    """(pred, truth) as (1, 1, R, R, R) tensors on ``device`` over the whole volume and over the
    wake region (outside it both set to the freestream, 1); hull voxels take the truth in both."""
    dev = torch.device(device)
    p = torch.from_numpy(np.where(solid, truth, pred).astype(np.float32))[None, None].to(dev)
    t = torch.from_numpy(np.asarray(truth, np.float32))[None, None].to(dev)
    w = torch.from_numpy(np.array(wake, bool))[None, None].to(dev)
    return {"all": (p, t), "wake": (torch.where(w, p, 1.0), torch.where(w, t, 1.0))}


@torch.no_grad()
def fid_feature_vectors(features: torch.nn.Module, pairs: dict) -> dict[str, list[float]]:
    """FID-encoder features of one condition: {'real', 'fake', 'real_wake', 'fake_wake'}."""
    out = {}
    for key, (a, b) in pairs.items():
        suffix = "" if key == "all" else "_wake"
        out["fake" + suffix] = features(a)[0].double().tolist()
        out["real" + suffix] = features(b)[0].double().tolist()
    return out


@torch.no_grad()
def lpips_values(model: torch.nn.Module, pairs: dict) -> dict[str, float]:
    """Mean LPIPS over the three orthogonal mid-slices, whole volume and wake region."""
    out = {}
    for key, (a, b) in pairs.items():
        # LPIPS expects [-1, 1]: v / U in [0, 2] maps there (clipped)
        sa = (mid_slices(a).clamp(0, 2) - 1.0).repeat(1, 3, 1, 1)
        sb = (mid_slices(b).clamp(0, 2) - 1.0).repeat(1, 3, 1, 1)
        out[key] = float(model(sa, sb).mean())
    return out


def load_lpips(net: str = "alex"):
    """An LPIPS model built from local weights only, or (None, reason)."""
    ok, info = lpips_availability(net)
    if not ok:
        return None, info
    import lpips

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return lpips.LPIPS(net=net, verbose=False).eval(), None


class _Precomputed(torch.nn.Module):
    """Identity 'feature extractor' so torchmetrics' FID accumulates features computed earlier."""

    def __init__(self, num_features: int):
        super().__init__()
        self.num_features = num_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x


def frechet_distance(real: np.ndarray, fake: np.ndarray) -> float:
    """Frechet distance between two feature sets (N, F), through torchmetrics' FID."""
    from torchmetrics.image.fid import FrechetInceptionDistance

    real, fake = np.asarray(real, np.float64), np.asarray(fake, np.float64)
    if len(real) < 2 or len(fake) < 2:
        return float("nan")
    fid = FrechetInceptionDistance(feature=_Precomputed(real.shape[1]), normalize=True)
    fid.update(torch.from_numpy(real), real=True)
    fid.update(torch.from_numpy(fake), real=False)
    return float(fid.compute())
