"""Deterministic synthetic XLUUV wakes: (U, theta) -> velocity magnitude field (docs/synthetic_wakes.md).

A stand-in for RANS, labelled ``synthetic-wake-v3`` in every file it writes: the analytic wake
model, term by term (sampling it on a grid is ``sampling.py``). The model is a sum of
classical analytic flows, each documented with formulas and sources in ``docs/synthetic_wakes.md``:

1. Free stream ``d = (cos theta, sin theta, 0)`` in the hull frame (water flows bow to stern, the
   crossflow toward +y, so +y is leeward).
2. Hull potential flow: a Rankine source-sink pair for the axial component (stagnation at the bow,
   speed-up along the sides) and a 2D doublet for the crossflow component, windowed to the hull.
3. Axisymmetric viscous wake from the stern along ``d``: self-similar far-wake laws,
   centreline deficit ~ s^(-2/3) and half-width ~ s^(1/3) (momentum conserving).
4. Propeller race from the actuator disk: a round-jet velocity excess with linear spreading and
   swirl that decays with the square of the jet width.
5. For theta > 0, the hull's crossflow wake (a 2D cylinder wake swept along the hull and carried
   along ``d``) and a leeward pair of counter-rotating Lamb-Oseen vortices whose circulation grows
   as sin^2(theta).
6. Inside the payload-bay cavity (open from below) the water is slow: the speed there is scaled
   by ``bay_cavity_speed``.
7. Weak Reynolds dependence: wake deficits scale with sqrt(C_f(Re) / C_f(Re_ref)) (ITTC-57).

Everything below is normalised by U and multiplied by U at the end, so the normalised field
depends on U only through Re.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import HullGeometry

SOURCE_TAG = "synthetic-wake-v3"  # v3: cell averages; calibrated at 64^3 and 128^3 (docs)
SPEED_RANGE = (0.1, 5.0)  # m/s, the paper's operating range
ANGLE_RANGE = (0.0, 60.0)  # deg, WAKESET's range (the paper benchmarks 0-50)
KINEMATIC_VISCOSITY = 0.0010314 / 1025.1627  # m^2/s, paper Table 2
REFINE_TOLERANCE = 1e-3  # |u - free stream| / U below which a voxel's centre stands for its average


@dataclass(frozen=True)
class WakeParameters:
    """Physical parameters of the synthetic wake (dimensionless unless a unit is given)."""

    # Potential flow.
    rankine_strength: float = 1.6  # hull blockage: source strength in units of pi a^2 U cos(theta) (v2: 1.0)
    core_regularisation_m: float = 0.3  # keeps singularities finite on coarse grids
    doublet_window_m: float = 1.5  # axial smoothing of the crossflow doublet at bow and stern
    # Axisymmetric viscous wake (s: distance behind the stern along d, m).
    wake_deficit: float = 0.28  # centreline deficit at the virtual origin, fraction of U (v2: 0.40)
    wake_width_m: float = 6.0  # Gaussian 1/e half-width at the virtual origin (v2: 4.0, v1: 2.2)
    wake_origin_m: float = 22.0  # virtual-origin offset s0 (v1: 11.0)
    wake_onset_m: float = 12.0  # the viscous region grows over this length ahead of the stern (v2: 3.0)
    # Propeller race (actuator disk, diameter from the hull geometry).
    race_excess: float = 0.15  # jet velocity excess at the disk, fraction of U (v1: 0.30)
    race_spread: float = 0.08  # jet half-width growth per metre downstream
    swirl: float = 0.15  # peak swirl velocity at the disk, fraction of U
    # Hull boundary layer, as the voxel grid sees it (displacement of the near-wall slow water).
    boundary_layer_deficit: float = 0.0  # deficit at the hull surface, fraction of U
    boundary_layer_thickness_m: float = 0.5  # 1/e thickness at the bow
    boundary_layer_growth: float = 0.05  # thickness growth per metre of hull length
    # Crossflow (theta > 0).
    crossflow_deficit: float = 0.50  # 2D wake deficit at its origin, fraction of U sin(theta) (v2: 0.55)
    crossflow_width_m: float = 5.0  # vertical 1/e half-width at origin (v2: 2.0)
    crossflow_origin_m: float = 4.0  # virtual-origin offset t0
    vortex_circulation: float = 2.5  # Gamma / (2 pi a U sin^2 theta)
    vortex_core_m: float = 1.5  # Lamb-Oseen core radius at separation
    vortex_core_growth: float = 0.03  # core radius growth per metre downstream
    vortex_decay_m: float = 120.0  # e-folding length of the circulation
    vortex_height_m: float = 1.0  # vertical offset of each vortex from the hull axis
    vortex_separation_from_stern_m: float = 8.0  # where the pair leaves the leeward side
    # Payload bay: a recessed cavity under the hull holds slow recirculating water.
    bay_cavity_speed: float = 0.6  # fraction of the local flow speed inside the bay (v2: 0.2)
    # Sampling onto the grid: sub-point spacing of the cell average (m); 0 = voxel centres only.
    cell_sample_m: float = 1.25  # (v2: 0, centres only)
    # Reynolds dependence.
    reynolds_exponent: float = 0.5
    reference_speed: float = 2.5  # m/s


@dataclass(frozen=True)
class SyntheticField:
    """One synthetic condition on a grid.

    velocity: (R, R, R) float32, m/s (0 inside the hull); solid: (R, R, R) bool;
    goal_index: (3,) voxel index of the bay goal; voxel_m: voxel edge (m); domain_m: (3,) m.
    """

    speed: float
    angle: float
    velocity: np.ndarray
    solid: np.ndarray
    goal_index: tuple[int, int, int]
    voxel_m: float
    domain_m: tuple[float, float, float]
    origin_m: tuple[float, float, float]
    source: str = SOURCE_TAG
    parameters: dict = field(default_factory=dict)


def check_condition(speed: float, angle: float) -> None:
    """Raise ValueError for (U, theta) outside the generator's documented range."""
    lo, hi = SPEED_RANGE
    if not (np.isfinite(speed) and lo - 1e-9 <= speed <= hi + 1e-9):
        raise ValueError(f"speed: expected {lo} to {hi} m/s, got {speed!r}")
    lo, hi = ANGLE_RANGE
    if not (np.isfinite(angle) and lo - 1e-9 <= angle <= hi + 1e-9):
        raise ValueError(f"angle: expected {lo} to {hi} degrees, got {angle!r}")


def skin_friction(reynolds: np.ndarray | float) -> np.ndarray | float:
    """ITTC-57 friction line C_f = 0.075 / (log10 Re - 2)^2."""
    return 0.075 / (np.log10(reynolds) - 2.0) ** 2


def reynolds_factor(speed: float, hull: HullGeometry, p: WakeParameters) -> float:
    """Scale of the normalised wake deficit at speed U relative to ``p.reference_speed``."""
    re = speed * hull.length / KINEMATIC_VISCOSITY
    re_ref = p.reference_speed * hull.length / KINEMATIC_VISCOSITY
    return float((skin_friction(re) / skin_friction(re_ref)) ** p.reynolds_exponent)


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _axis_frame(p: np.ndarray, origin: np.ndarray, direction: np.ndarray):
    """Distance ``s`` along ``direction`` from ``origin``, radial vector and radius to that axis."""
    rel = p - origin
    s = rel @ direction
    radial = rel - s[..., None] * direction
    r = np.sqrt(np.einsum("...i,...i->...", radial, radial))
    return s, radial, r


def flow_components(
    points: np.ndarray, angle: float, hull: HullGeometry = HullGeometry(), p: WakeParameters = WakeParameters()
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised flow at ``points`` (N, 3) m for heading ``angle`` (deg).

    Returns ``(base, deficit)``: ``base`` (N, 3) is the inviscid flow plus race, swirl and
    vortices, in units of U; ``deficit`` (N,) is the Reynolds-scalable viscous wake deficit in
    units of U. The normalised velocity is ``base - f_Re * deficit * d``.
    """
    th = np.deg2rad(angle)
    d = np.array([np.cos(th), np.sin(th), 0.0])
    a = hull.equivalent_radius
    eps2 = p.core_regularisation_m**2
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    base = np.broadcast_to(d, points.shape).copy()

    # Axial potential flow: Rankine source and sink of strength m = pi a^2 U cos(theta), half a
    # radius inside bow and stern, so the front stagnation point (a/2 ahead of a point source in
    # a uniform stream) falls on the bow.
    m = p.rankine_strength * np.pi * a * a * np.cos(th)
    for xs, sign in ((hull.bow_x + 0.5 * a, 1.0), (hull.stern_x - 0.5 * a, -1.0)):
        rel = points - np.array([xs, 0.0, 0.0])
        r2 = np.einsum("ij,ij->i", rel, rel) + eps2
        base += (sign * m / (4.0 * np.pi)) * rel / (r2 * np.sqrt(r2))[:, None]

    # Crossflow potential: 2D doublet of radius a in the (y, z) plane, windowed to the hull.
    if np.sin(th) > 0:
        w = p.doublet_window_m
        window = 0.5 * (np.tanh((x - hull.bow_x) / w) - np.tanh((x - hull.stern_x) / w))
        r2 = y * y + z * z + eps2
        coef = np.sin(th) * a * a * window / (r2 * r2)
        base[:, 1] -= coef * (y * y - z * z)
        base[:, 2] -= coef * 2.0 * y * z

    stern = np.array([hull.stern_x, 0.0, 0.0])
    s, radial, r = _axis_frame(points, stern, d)
    onset = _smoothstep((s + p.wake_onset_m) / p.wake_onset_m)
    se = np.maximum(s, 0.0) + p.wake_origin_m

    # Axisymmetric far wake: W ~ (s0/se)^(2/3), b ~ (se/s0)^(1/3), so W b^2 is constant.
    ratio = se / p.wake_origin_m
    width = p.wake_width_m * ratio ** (1.0 / 3.0)
    deficit = p.wake_deficit * ratio ** (-2.0 / 3.0) * np.exp(-((r / width) ** 2)) * onset

    # Hull boundary layer: deficit decaying away from the (equivalent circular) hull surface,
    # thickening from bow to stern, where it hands over to the wake.
    if p.boundary_layer_deficit > 0:
        sec = hull.section_scale(np.clip(x, hull.bow_x, hull.stern_x))
        rr = np.sqrt(y * y + z * z)
        dist = np.maximum(rr - a * sec, 0.0) + np.maximum(x - hull.stern_x, 0.0) + np.maximum(hull.bow_x - x, 0.0)
        delta = p.boundary_layer_thickness_m + p.boundary_layer_growth * np.clip(x - hull.bow_x, 0.0, hull.length)
        bl = p.boundary_layer_deficit * np.exp(-dist / delta)
        deficit = deficit + bl - deficit * bl

    # Crossflow wake: trace back along d to the hull's vertical plane y = 0.
    if np.sin(th) > 1e-3:
        t = y / np.sin(th)
        x0 = x - t * np.cos(th)
        along = 0.5 * (np.tanh((x0 - hull.bow_x) / 1.0) - np.tanh((x0 - hull.stern_x) / 1.0))
        te = np.maximum(t, 0.0) + p.crossflow_origin_m
        cr = te / p.crossflow_origin_m
        cw = p.crossflow_width_m * np.sqrt(cr)
        lee = _smoothstep((t + a) / (2 * a))
        cross = p.crossflow_deficit * np.sin(th) / np.sqrt(cr) * np.exp(-((z / cw) ** 2)) * along * lee
        deficit = deficit + cross - deficit * cross

    # Propeller race: round jet of radius r_p spreading linearly, swirl ~ (r_p / b)^2.
    rp = 0.5 * hull.disk_diameter
    bj = rp + p.race_spread * np.maximum(s, 0.0)
    prof = np.exp(-((r / bj) ** 2)) * onset
    base += (p.race_excess * (rp / bj) * prof)[:, None] * d
    with np.errstate(invalid="ignore", divide="ignore"):
        e_r = np.where(r[:, None] > 1e-9, radial / np.maximum(r, 1e-9)[:, None], 0.0)
    e_t = np.cross(d, e_r)
    # Swirl profile q exp((1 - q^2) / 2), q = r / b, peaks at r = b with the value 1.
    q = r / bj
    swirl = p.swirl * (rp / bj) ** 2 * q * np.exp(0.5 * (1.0 - q * q)) * onset
    base += swirl[:, None] * e_t

    # Leeward counter-rotating vortex pair, circulation ~ sin^2(theta).
    if np.sin(th) > 1e-3:
        gamma0 = p.vortex_circulation * 2.0 * np.pi * a * np.sin(th) ** 2
        xsep = hull.stern_x - p.vortex_separation_from_stern_m
        for zc, sign in ((p.vortex_height_m, 1.0), (-p.vortex_height_m, -1.0)):
            o = np.array([xsep, a, zc])
            sv, rad_v, rv = _axis_frame(points, o, d)
            grow = np.maximum(sv, 0.0)
            rc = p.vortex_core_m + p.vortex_core_growth * grow
            gam = gamma0 * np.exp(-grow / p.vortex_decay_m) * _smoothstep((sv + 2.0) / 4.0)
            rvs = np.maximum(rv, 1e-6)
            vt = gam / (2.0 * np.pi * rvs) * (1.0 - np.exp(-((rvs / rc) ** 2)))
            e_rv = rad_v / rvs[:, None]
            base += (sign * vt)[:, None] * np.cross(d, e_rv)
    return base, deficit


def velocity_at(
    points: np.ndarray,
    speed: float,
    angle: float,
    hull: HullGeometry = HullGeometry(),
    params: WakeParameters = WakeParameters(),
) -> np.ndarray:
    """Velocity magnitude (N,) m/s at arbitrary ``points`` (N, 3) m; no solid masking."""
    check_condition(speed, angle)
    base, deficit = flow_components(np.asarray(points, np.float64), angle, hull, params)
    d = np.array([np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle)), 0.0])
    u = base - (reynolds_factor(speed, hull, params) * deficit)[:, None] * d
    return speed * np.sqrt(np.einsum("ij,ij->i", u, u))


# Sampling on a grid: surrogates/data/sampling.py (synthesize, synthesize_many); condition ranges:
# surrogates/data/ranges.py (condition_grid, parse_range).
