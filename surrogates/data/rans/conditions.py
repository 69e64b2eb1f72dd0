"""Conditions of a RANS build: their folder names, the plan of (speed, angle) pairs, shards and
the solving order."""

from __future__ import annotations

import math

from ..ranges import condition_grid, condition_key

BAY_NOTE = (
    "bay cavity closed in the flow solution (its flow is pseudo-steady and reaches no residual "
    "target); water voxels without cells take their neighbours' mean"
)


def source_tag(
    version: str, propeller=None, layers: bool = False, turbulence: str = "kOmegaSST", bay_open: bool = False
) -> str:
    """The dataset's ``source``: solver, model, and the propelled / layered / open-bay case's parts
    (``openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers`` for the paper's case with the bay
    closed, ``...-layers-bay`` with it open, ``...-simpleFoam-realizableKE-...`` with the paper's model)."""
    tag = f"openfoam-{version.split('-')[0]}-simpleFoam-{turbulence}"
    if propeller is not None:
        tag += "-disk" + ("-swirl" if propeller.swirl else "")
    return tag + ("-layers" if layers else "") + ("-bay" if bay_open else "")


def solver_name(version: str, turbulence: str = "kOmegaSST") -> str:
    return f"OpenFOAM {version} simpleFoam {turbulence}"


def _fmt(v: float) -> str:
    return f"{v + 0.0:.3f}"  # + 0.0: -0.0 names the same folder as 0


def condition_name(speed: float, angle: float) -> str:
    """The case folder of a condition: the precision of :func:`condition_key` (1e-3)."""
    s, a = condition_key(speed, angle)
    return f"U{_fmt(s)}_A{_fmt(a)}"


def mesh_name(angle: float, band: str | None = None) -> str:
    """The mesh folder of a heading (and of a layer band: one mesh per band of speeds)."""
    return f"mesh_A{_fmt(condition_key(1.0, angle)[1])}" + (f"_{band}" if band else "")


def parse_shard(text: str | None) -> tuple[int, int]:
    """``i/n`` (0 <= i < n) -> (i, n); None -> (0, 1)."""
    if text is None:
        return 0, 1
    try:
        i, n = (int(v) for v in str(text).split("/"))
    except ValueError:
        raise ValueError(f"--shard: expected i/n with whole numbers, got {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"--shard: expected 0 <= i < n, got {text!r}")
    return i, n


def plan_conditions(speeds: str, angles: str, shard: str | None = None) -> list[tuple[float, float]]:
    """(speed, angle) pairs at the folder names' precision, sorted by angle then speed; shard ``i/n``
    takes the i-th contiguous block, so a shard holds whole headings where it can (one mesh each,
    neighbours to restart from). Two values closer than that precision are refused."""
    sp, an = condition_grid(speeds, angles)
    seen: dict[tuple[float, float], tuple[float, float]] = {}
    for s, a in zip(sp.tolist(), an.tolist()):
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"--speeds: expected finite speeds > 0 m/s, got {s:g}")
        if not (math.isfinite(a) and -90 < a < 90):
            raise ValueError(f"--angles: expected finite headings in (-90, 90) deg, got {a:g}")
        key = condition_key(s, a)
        key = (key[0] + 0.0, key[1] + 0.0)
        if key in seen and seen[key] != (round(s, 6), round(a, 6)):
            (s0, a0) = seen[key]
            which = "--speeds" if s0 != round(s, 6) else "--angles"
            raise ValueError(
                f"{which}: {s0:g} m/s, {a0:g} deg and {s:g} m/s, {a:g} deg are one condition at the "
                f"folder names' precision (0.001); expected values at least 0.001 apart"
            )
        seen[key] = (round(s, 6), round(a, 6))
    pairs = sorted(seen, key=lambda p: (p[1], p[0]))
    i, n = parse_shard(shard)
    lo, hi = (len(pairs) * i) // n, (len(pairs) * (i + 1)) // n
    return pairs[lo:hi]


def spread_order(values) -> list[float]:
    """``values`` reordered so every prefix spans their range: middle, ends, then midpoints of the
    widest gaps (a build stopped part-way still covers every speed band)."""
    vals = sorted(set(float(v) for v in values))
    if len(vals) <= 2:
        return vals[::-1]
    order = [len(vals) // 2, len(vals) - 1, 0]
    while len(order) < len(vals):
        taken = sorted(order)
        gaps = [(taken[i + 1] - taken[i], taken[i]) for i in range(len(taken) - 1) if taken[i + 1] - taken[i] > 1]
        width, lo = max(gaps)
        order.append(lo + width // 2)
    return [vals[i] for i in order]


def schedule(pairs) -> list[tuple[float, float]]:
    """Solving order: rounds of one speed (in :func:`spread_order`) over every heading, so the
    first round meshes each heading once and later rounds restart from a solved neighbour."""
    speeds = spread_order(s for s, _ in pairs)
    rank = {s: i for i, s in enumerate(speeds)}
    return sorted(pairs, key=lambda p: (rank[p[0]], p[1]))
