"""Slice figure of the synthetic wakes (docs/figures/synthetic_slices.png)."""

from __future__ import annotations

from pathlib import Path

from .sampling import synthesize
from .slices import axis_slices
from .synthetic import SOURCE_TAG


def slice_figure(out: str | Path, resolution: int = 128, speed: float = 2.0, angles=(0.0, 20.0, 40.0)) -> Path:
    """Horizontal (z = 0) and vertical (y = 0) planes of v / U at each heading angle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(angles), figsize=(4.2 * len(angles), 7.6), constrained_layout=True)
    for c, ang in enumerate(angles):
        f = synthesize(speed, ang, resolution)
        h, v = axis_slices(f.velocity / speed)
        ext = [-0.5 * f.domain_m[0], 0.5 * f.domain_m[0]] * 2
        for r, (img, name, ylab) in enumerate(((h, "horizontal z = 0", "y (m)"), (v, "vertical y = 0", "z (m)"))):
            ax = axes[r, c]
            im = ax.imshow(img.T, origin="lower", extent=ext, cmap="viridis", vmin=0.75, vmax=1.1)
            ax.set_title(f"{name}, theta = {ang:.0f} deg")
            ax.set_xlabel("x (m), bow -> stern")
            ax.set_ylabel(ylab)
    fig.colorbar(im, ax=axes, shrink=0.6, label="v / U")
    fig.suptitle(f"{SOURCE_TAG}, U = {speed} m/s, {resolution}^3 (synthetic stand-in, not CFD)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
