"""Figures made during training (validation slices)."""

from __future__ import annotations

import numpy as np


def _planes(a: np.ndarray) -> list[np.ndarray]:
    """(2, R, R) slice pair or (1, R, R, R) volume -> [horizontal, vertical] planes."""
    from surrogates.data.slices import axis_slices

    if a.ndim == 3:
        return [a[0], a[1]]
    h, v = axis_slices(a[0])
    return [h, v]


def slice_comparison_figure(pred: np.ndarray, true: np.ndarray, title: str):
    """Predicted vs true horizontal and vertical planes and their difference (v / U)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P, T = _planes(pred), _planes(true)
    fig, axes = plt.subplots(2, 3, figsize=(10, 6.4), constrained_layout=True)
    for r, name in enumerate(("horizontal z = 0", "vertical y = 0")):
        lo, hi = float(min(T[r].min(), 0.75)), float(max(T[r].max(), 1.05))
        for c, (img, lab) in enumerate(((P[r], "predicted"), (T[r], "true"))):
            im = axes[r, c].imshow(img.T, origin="lower", cmap="viridis", vmin=lo, vmax=hi)
            axes[r, c].set_title(f"{lab}, {name}")
        fig.colorbar(im, ax=axes[r, :2], shrink=0.8, label="v / U")
        d = P[r] - T[r]
        m = float(np.abs(d).max()) or 1e-6
        im2 = axes[r, 2].imshow(d.T, origin="lower", cmap="RdBu_r", vmin=-m, vmax=m)
        axes[r, 2].set_title("predicted - true")
        fig.colorbar(im2, ax=axes[r, 2], shrink=0.8)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title)
    return fig
