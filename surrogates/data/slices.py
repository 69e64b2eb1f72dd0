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
