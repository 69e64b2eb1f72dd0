"""SSIM's separable Gaussian filtering of 3D volumes on the CPU, without autograd (numba).

The forward half of ``surrogates.metrics.separable_filter`` and ``ssim_map`` for what evaluation
needs: SSIM's five Gaussian-weighted moment maps of a 128^3 pair, and the map itself
(:func:`ssim_map3d`: 0.05 s at 128^3 here, against 0.25 s for the torch in-place path and 3.1 s
for torchmetrics' dense kernel). Torch does that as 33 whole-volume in-place adds
(0.25 s at 128^3 here, memory-bound) and ``torch.conv3d`` with a (K, 1, 1) kernel is slower still
(1.0 s); ``scipy.ndimage.correlate1d`` takes 0.22 s. Here each axis is one pass that reads the
K input rows it needs while they are in cache and accumulates in registers, the reflect padding
is read through mirrored indices rather than copied, and the innermost loop runs along a
contiguous row, so it vectorises.

The arithmetic is the torch path's: fp32 taps, fp32 accumulation, taps applied in order
(``out = x[0] t[0]; out += x[k] t[k]``), so the two agree to float32 rounding (tested).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _mirror(i, n):
    """torch's 'reflect' padding: the edge sample is not repeated (index -1 reads 1)."""
    if i < 0:
        return -i
    if i >= n:
        return 2 * (n - 1) - i
    return i


@njit(cache=True)
def _filter_last(x, taps, out):
    """Along the contiguous axis of x (M, W)."""
    M, W = x.shape
    K = taps.shape[0]
    r = K // 2
    buf = np.empty(W + 2 * r, np.float32)
    for m in range(M):
        for i in range(W + 2 * r):
            buf[i] = x[m, _mirror(i - r, W)]
        t0 = taps[0]
        for w in range(W):
            out[m, w] = buf[w] * t0
        for k in range(1, K):
            tk = taps[k]
            for w in range(W):
                out[m, w] += buf[w + k] * tk


@njit(cache=True)
def _filter_middle(x, taps, out):
    """Along axis 1 of x (N, H, W): whole rows of W at a time."""
    N, H, W = x.shape
    K = taps.shape[0]
    r = K // 2
    for n in range(N):
        for h in range(H):
            src = x[n, _mirror(h - r, H)]
            t0 = taps[0]
            dst = out[n, h]
            for w in range(W):
                dst[w] = src[w] * t0
            for k in range(1, K):
                src = x[n, _mirror(h + k - r, H)]
                tk = taps[k]
                for w in range(W):
                    dst[w] += src[w] * tk


@njit(cache=True)
def _moments_last(x, y, shift, taps, out):
    """The five SSIM moment maps of rows x, y (M, W) about ``shift``, filtered along W:
    out (5, M, W) = filtered x', y', x'^2, y'^2, x'y' with x' = x - shift, y' = y - shift."""
    M, W = x.shape
    K = taps.shape[0]
    r = K // 2
    buf = np.empty((5, W + 2 * r), np.float32)
    for m in range(M):
        for i in range(W + 2 * r):
            j = _mirror(i - r, W)
            a = x[m, j] - shift
            b = y[m, j] - shift
            buf[0, i] = a
            buf[1, i] = b
            buf[2, i] = a * a
            buf[3, i] = b * b
            buf[4, i] = a * b
        for c in range(5):
            t0 = taps[0]
            for w in range(W):
                out[c, m, w] = buf[c, w] * t0
            for k in range(1, K):
                tk = taps[k]
                for w in range(W):
                    out[c, m, w] += buf[c, w + k] * tk


@njit(cache=True)
def _ssim_from_moments(m, shift, c1, c2, out):
    """SSIM per voxel from the filtered moments m (5, N) about ``shift`` (the formula of
    ``surrogates.metrics.ssim_map``, variances clamped at 0)."""
    N = m.shape[1]
    for i in range(N):
        mx, my = m[0, i], m[1, i]
        vx = max(m[2, i] - mx * mx, np.float32(0.0))
        vy = max(m[3, i] - my * my, np.float32(0.0))
        cxy = m[4, i] - mx * my
        mx += shift
        my += shift
        out[i] = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))


def ssim_map3d(x: np.ndarray, y: np.ndarray, taps: np.ndarray, c1: float, c2: float) -> np.ndarray:
    """The SSIM map of ``surrogates.metrics.ssim_map`` for one pair of volumes x, y (D, H, W)
    float32 with window ``taps`` (K,): moments formed inside the first filter pass, the formula
    in one pass at the end (no intermediate whole-volume arrays). (D, H, W) float32."""
    x = np.ascontiguousarray(x, np.float32)
    y = np.ascontiguousarray(y, np.float32)
    taps = np.ascontiguousarray(taps, np.float32)
    D, H, W = x.shape
    if min(D, H, W) <= taps.shape[0] // 2:
        raise ValueError(
            f"ssim_map3d: every axis must be longer than {taps.shape[0] // 2} for reflect padding, got {x.shape}"
        )
    shift = np.float32(y.mean(dtype=np.float64))
    a = np.empty((5, D, H, W), np.float32)
    _moments_last(x.reshape(D * H, W), y.reshape(D * H, W), shift, taps, a.reshape(5, D * H, W))
    b = np.empty_like(a)
    _filter_middle(a.reshape(5 * D, H, W), taps, b.reshape(5 * D, H, W))
    _filter_middle(b.reshape(5, D, H * W), taps, a.reshape(5, D, H * W))
    out = np.empty((D, H, W), np.float32)
    _ssim_from_moments(a.reshape(5, -1), shift, np.float32(c1), np.float32(c2), out.reshape(-1))
    return out


def filter3d(x: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Correlate every volume of ``x`` (N, D, H, W) float32 with ``taps`` (K,) along D, H and W,
    reflect-padded by K // 2 (each axis longer than K // 2): (N, D, H, W) float32."""
    x = np.ascontiguousarray(x, np.float32)
    taps = np.ascontiguousarray(taps, np.float32)
    N, D, H, W = x.shape
    if min(D, H, W) <= taps.shape[0] // 2:
        raise ValueError(
            f"filter3d: every axis must be longer than {taps.shape[0] // 2} for reflect padding, got {x.shape[1:]}"
        )
    a = np.empty_like(x)
    _filter_last(x.reshape(N * D * H, W), taps, a.reshape(N * D * H, W))
    b = np.empty_like(x)
    _filter_middle(a.reshape(N * D, H, W), taps, b.reshape(N * D, H, W))
    # axis D is the middle axis of the (N, D, H * W) view
    _filter_middle(b.reshape(N, D, H * W), taps, a.reshape(N, D, H * W))
    return a
