"""Field similarity shared by the training losses and the evaluation's scores: SSIM, and the
separable Gaussian filter it is built on, on (B, C, *spatial) tensors (2D slices or volumes).

One definition for both sides, so the SSIM a model is trained on is the SSIM it is scored with.
On a CPU with no gradient wanted, the 3D filter and SSIM take the fused numba passes of
``surrogates.cpu_kernels.separable`` (the same numbers, several times faster).
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import torch
import torch.nn.functional as F


# --- precision -------------------------------------------------------------------------------------
@contextlib.contextmanager
def full_precision(x: torch.Tensor):
    """Autocast off for ``x``'s device: filters and moment sums run in fp32 (or the input's wider
    dtype) even inside ``torch.autocast``.

    Autocast casts ``conv2d``/``conv3d`` inputs to bf16/fp16 whatever their dtype, so converting
    the tensors to fp32 is not enough: under bf16 the 11-tap Gaussian means of x^2 and y^2 lose
    their low bits and ``E[x^2] - E[x]^2`` (the local variance SSIM divides by) is mostly
    rounding noise (SSIM 0.516 instead of 0.701 on a 64^3 pair).
    """
    with torch.autocast(device_type=x.device.type, enabled=False):
        yield


def gaussian_kernel1d(sigma: float, radius: int | None = None, device=None, dtype=torch.float32) -> torch.Tensor:
    radius = int(math.ceil(3 * sigma)) if radius is None else radius
    x = torch.arange(-radius, radius + 1, device=device, dtype=dtype)
    k = torch.exp(-0.5 * (x / sigma) ** 2)
    return k / k.sum()


class _ValidFilter1d(torch.autograd.Function):
    """1D correlation of ``x`` with ``taps`` along ``axis``, 'valid' (the axis shrinks by K - 1).

    Written as K scaled, shifted in-place adds rather than a ``conv3d`` with a (K, 1, 1) kernel:
    on a CPU in fp32 the convolution's backward is about 13x slower (2.9 s against 0.22 s for 20
    64^3 volumes, forward and backward, one thread), and fp32 is what autocast must not take
    away from SSIM. The backward is the transposed sum, again in place; taps are Python floats,
    so nothing waits on the device.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, taps: tuple[float, ...], axis: int) -> torch.Tensor:
        n = x.shape[axis] - len(taps) + 1
        ctx.taps, ctx.axis, ctx.n_in = taps, axis, x.shape[axis]
        out = x.narrow(axis, 0, n) * taps[0]
        for k in range(1, len(taps)):
            out.add_(x.narrow(axis, k, n), alpha=taps[k])
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        shape = list(grad.shape)
        shape[ctx.axis] = ctx.n_in
        gx = grad.new_zeros(shape)
        n = grad.shape[ctx.axis]
        for k, w in enumerate(ctx.taps):
            gx.narrow(ctx.axis, k, n).add_(grad, alpha=w)
        return gx, None, None


def _fused_cpu_path(*xs: torch.Tensor) -> bool:
    """Volumes on a CPU that no gradient will flow through: the numba passes of
    ``surrogates.cpu_kernels.separable`` serve them (the same numbers, several times faster)."""
    from .cpu_kernels import enabled

    return enabled() and all(
        x.dim() == 5 and x.device.type == "cpu" and not (torch.is_grad_enabled() and x.requires_grad) for x in xs
    )


def separable_filter(
    x: torch.Tensor, kernel: torch.Tensor | tuple[float, ...], padding: str = "reflect"
) -> torch.Tensor:
    """Convolve every channel of x (B, C, *spatial) with ``kernel`` (K,) along each spatial axis.

    ``padding="reflect"`` keeps the shape; ``"valid"`` shrinks each axis by K - 1. The kernel may
    be a tensor or a tuple of floats (no device sync); it is applied as a correlation, which for
    the symmetric Gaussian is the same thing.
    """
    taps = (
        tuple(float(v) for v in kernel.detach().cpu()) if torch.is_tensor(kernel) else tuple(float(v) for v in kernel)
    )
    dims = x.dim() - 2
    r = len(taps) // 2
    if padding == "reflect" and dims == 3 and x.dtype == torch.float32 and _fused_cpu_path(x):
        # no gradient wanted on a CPU: one fused pass per axis (surrogates.cpu_kernels.separable), 7x faster
        from .cpu_kernels.separable import filter3d

        B, C = x.shape[:2]
        out = filter3d(x.detach().reshape(B * C, *x.shape[2:]).numpy(), np.asarray(taps))
        return torch.from_numpy(out).reshape(x.shape)
    y = x
    if padding == "reflect":
        B, C = x.shape[:2]
        # F.pad's reflect mode wants (N, C, *spatial) with at most 3 spatial dims
        y = F.pad(x.reshape(B * C, 1, *x.shape[2:]), [r, r] * dims, mode="reflect").reshape(
            B, C, *(n + 2 * r for n in x.shape[2:])
        )
    for axis in range(2, 2 + dims):
        y = _ValidFilter1d.apply(y, taps, axis)
    return y


# --- SSIM ------------------------------------------------------------------------------------------
def ssim_map(
    pred: torch.Tensor,
    target: torch.Tensor,
    data_range: float = 1.0,
    kernel_size: int = 11,
    sigma: float = 1.5,
    k1: float = 0.01,
    k2: float = 0.03,
) -> torch.Tensor:
    """Per-voxel SSIM map (B, C, *spatial) with a separable Gaussian window (2D or 3D).

    The definition torchmetrics' ``structural_similarity_index_measure`` uses (window of
    ``kernel_size`` taps, reflect padding by K // 2, variances clamped at 0), but separable 1D
    filters instead of one dense K^3 kernel, and the local moments taken about the target's
    mean: fields of v / U sit near 1, where E[x^2] - E[x]^2 in fp32 cancels to noise (torchmetrics'
    fp32 3D SSIM is off by 3e-3 on a 64^3 wake pair; this is within 1e-4 of the float64 value).
    Computed in fp32 or wider even inside ``torch.autocast`` (:func:`full_precision`).
    """
    c1, c2 = (k1 * data_range) ** 2, (k2 * data_range) ** 2
    dtype = torch.float32 if pred.dtype in (torch.float16, torch.bfloat16) else pred.dtype
    if _fused_cpu_path(pred, target) and dtype == torch.float32:
        from .cpu_kernels.separable import ssim_map3d

        kern = gaussian_kernel1d(sigma, kernel_size // 2, dtype=torch.float64).numpy()
        B, C = pred.shape[:2]
        p, t = (
            pred.detach().float().reshape(B * C, *pred.shape[2:]).numpy(),
            target.detach().float().reshape(B * C, *pred.shape[2:]).numpy(),
        )
        return torch.from_numpy(np.stack([ssim_map3d(p[i], t[i], kern, c1, c2) for i in range(B * C)])).reshape(
            pred.shape
        )
    with full_precision(pred):
        x, y = pred.to(dtype), target.to(dtype)
        shift = y.detach().mean()
        x, y = x - shift, y - shift
        kern = gaussian_kernel1d(sigma, kernel_size // 2, dtype=torch.float64)
        C = x.shape[1]
        m = separable_filter(torch.cat([x, y, x * x, y * y, x * y], dim=1), kern, padding="reflect")
        mx, my, exx, eyy, exy = m.split(C, dim=1)
        vx, vy = (exx - mx * mx).clamp_min(0.0), (eyy - my * my).clamp_min(0.0)
        cxy = exy - mx * my
        mx, my = mx + shift, my + shift
        return ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))


def ssim(
    pred: torch.Tensor,
    target: torch.Tensor,
    data_range: float = 1.0,
    kernel_size: int = 11,
    sigma: float = 1.5,
    k1: float = 0.01,
    k2: float = 0.03,
) -> torch.Tensor:
    """Mean SSIM over every voxel (an fp32-or-wider scalar): the mean of :func:`ssim_map`; its
    backward is cheap in 3D because the filters are separable."""
    return ssim_map(pred, target, data_range, kernel_size, sigma, k1, k2).mean()
