"""Mirror symmetries of the flow, imposed on a predicted field.

A field of |v| on the hull-centred grid (x, y, z order; the hull axis y = z = 0 lies midway
across the y and z axes, :mod:`surrogates.data.slices`) keeps two exact mirror symmetries when
the body and the inflow do:

* ``z``: the plane z = 0, at every heading, when the hull is symmetric top to bottom, the inflow
  lies in the horizontal plane and no gravity, buoyancy or free surface enters the equations (the
  project's RANS cases: the truth differs from its z-mirror by at most 0.1 % of U);
* ``y``: the plane y = 0, at heading 0 only, when the hull is port/starboard symmetric.

Averaging a prediction with its mirror image is the orthogonal projection onto the symmetric
fields, so against a truth that has the symmetry it never increases the squared error and halves
the part of the error that the mirror does not repeat (a generator's voxel-scale noise).
:func:`check_symmetry` refuses a dataset whose solid mask or training fields do not have it.
"""

from __future__ import annotations

import numpy as np

MIRRORS = {"z": (-1, None), "y": (-2, 0.0)}  # name: (axis from the end, the only heading in deg, or None: all)
TOLERANCE = 2e-3  # most a training field may differ from its mirror image, in units of its speed


def symmetry_names(symmetry, key: str = "symmetry") -> tuple[str, ...]:
    """``symmetry`` (None or a list of names) checked: a sorted tuple of distinct names of
    MIRRORS; ``key`` names the setting in the message."""
    expected = (
        f"expected a list of some of {sorted(MIRRORS)} (z: top/bottom at every heading, "
        "y: port/starboard at heading 0), e.g. [z, y]"
    )
    if isinstance(symmetry, (str, bytes)):
        raise ValueError(f"{key}={symmetry!r}: {expected}")
    names = tuple(sorted({str(n) for n in (symmetry or ())}))
    bad = [n for n in names if n not in MIRRORS]
    if bad:
        raise ValueError(f"{key}={list(symmetry)!r}: unknown plane(s) {bad}; {expected}")
    return names


def applies(name: str, angle: float) -> bool:
    heading = MIRRORS[name][1]
    return heading is None or abs(float(angle) - heading) < 1e-6


def mirror_average(volume, angle: float, symmetry):
    """``volume`` (..., R, R, R) (numpy or torch) averaged with its mirror image about each plane
    of ``symmetry`` that holds at ``angle`` deg; the input itself when none does."""
    flip = np.flip if isinstance(volume, np.ndarray) else (lambda t, ax: t.flip(ax))  # numpy or torch
    for name in symmetry_names(symmetry):
        if applies(name, angle):
            volume = 0.5 * (volume + flip(volume, MIRRORS[name][0]))
    return volume


def check_symmetry(
    solid: np.ndarray, velocity, speed: np.ndarray, angle: np.ndarray, indices, symmetry, where: str
) -> None:
    """Refuse ``symmetry`` unless the solid mask (R, R, R) is its own mirror image and so are
    the fields ``velocity[i]`` (m/s, of speed ``speed[i]``) of the conditions ``indices`` (the
    checkpoints' training conditions, up to 8 of them, evenly spaced) where each plane holds,
    within TOLERANCE x speed. ``where`` names the dataset in the message."""
    for name in symmetry_names(symmetry):
        ax = MIRRORS[name][0]
        if not np.array_equal(solid, np.flip(solid, ax)):
            raise ValueError(
                f"{where}: field 'solid' is not symmetric about the {name} = 0 plane: expected a "
                f"mirror-symmetric hull for symmetry {name}"
            )
        idx = [int(i) for i in indices if applies(name, angle[int(i)])]
        for i in idx[:: max(1, len(idx) // 8)][:8]:
            v = np.asarray(velocity[i], np.float64)
            worst = float(np.abs(v - np.flip(v, ax)).max()) / float(speed[i])
            if worst > TOLERANCE:
                raise ValueError(
                    f"{where}: field 'velocity' at {float(speed[i]):g} m/s, {float(angle[i]):g} deg "
                    f"differs from its {name}-mirror by {worst:.2%} of the speed: "
                    f"expected at most {TOLERANCE:.1%} for symmetry {name} (a body, inflow or physics "
                    "that is not symmetric about that plane)"
                )
