"""Horizontal and vertical planes through the hull axis (the slice models' inputs and outputs).

The hull axis is the line y = z = 0, which sits on a voxel boundary when R is even (the grid is
hull-centred). The plane "through the axis" is then the mean of the two voxel layers beside it,
so a port/starboard-symmetric field gives a symmetric slice and nothing is shifted by half a voxel.
Works on numpy arrays and torch tensors alike, with any leading batch dimensions.
"""

from __future__ import annotations


def axis_layers(resolution: int) -> tuple[int, int]:
    """The one or two voxel layers the hull axis passes through (equal for odd R)."""
    R = int(resolution)
    return (R // 2 - 1, R // 2) if R % 2 == 0 else (R // 2, R // 2)


def horizontal_slice(volume):
    """Plane z = 0 (x, y): volume (..., R, R, R) in (x, y, z) order -> (..., R, R)."""
    a, b = axis_layers(volume.shape[-1])
    return 0.5 * (volume[..., :, :, a] + volume[..., :, :, b])


def vertical_slice(volume):
    """Plane y = 0 (x, z): volume (..., R, R, R) in (x, y, z) order -> (..., R, R)."""
    a, b = axis_layers(volume.shape[-2])
    return 0.5 * (volume[..., :, a, :] + volume[..., :, b, :])


def axis_slices(volume):
    """Both planes: ``(horizontal, vertical)``, each (..., R, R)."""
    return horizontal_slice(volume), vertical_slice(volume)


def impose_axis_slices(volume, horizontal, vertical):
    """A copy of ``volume`` whose :func:`axis_slices` are ``(horizontal, vertical)``.

    volume (..., R, R, R) in (x, y, z) order; horizontal (..., R, R) over (x, y) and vertical
    (..., R, R) over (x, z), in the volume's units. Only the one or two voxel layers beside each
    plane change, each by that plane's residual, spread equally over them. The two planes share
    the hull axis line; where they differ on it, both are first moved to their mean there, so
    both hold exactly afterwards (the second step leaves the first plane's layer means alone
    once the planes agree on the line).
    """
    copy = (lambda t: t.clone()) if hasattr(volume, "clone") else (lambda t: t.copy())
    R = volume.shape[-1]
    if volume.shape[-3:] != (R, R, R) or tuple(horizontal.shape[-2:]) != (R, R) or tuple(vertical.shape[-2:]) != (R, R):
        raise ValueError(
            f"impose_axis_slices: volume {tuple(volume.shape)}, planes "
            f"{tuple(horizontal.shape)} and {tuple(vertical.shape)}: expected (..., R, R, R) "
            "and (..., R, R)"
        )
    layers = sorted(set(axis_layers(R)))
    h, v, out = copy(horizontal), copy(vertical), copy(volume)
    line_h = sum(h[..., :, k] for k in layers) / len(layers)  # the axis line as each plane sees it, (..., R) over x
    line_v = sum(v[..., :, k] for k in layers) / len(layers)
    shift = 0.5 * (line_v - line_h)
    for k in layers:
        h[..., :, k] += shift
        v[..., :, k] -= shift
    d = h - horizontal_slice(out)
    for k in layers:
        out[..., :, :, k] += d
    d = v - vertical_slice(out)
    for k in layers:
        out[..., :, k, :] += d
    return out
