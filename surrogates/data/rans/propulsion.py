"""The propeller as an actuator disk: momentum sources in a ring of cells behind the transom.

The disk is an annulus (``diameter_m`` outside, ``hub_diameter_m`` inside, ``thickness_m`` along
the hull axis) centred ``gap_m`` behind the flat transom, on the hull axis, the same at every
heading (the hull is fixed in the grid; the inflow turns). Its cells are split into ``sectors``
azimuthal cellZones; each gets an OpenFOAM ``vectorSemiImplicitSource`` (Debian's v1912 ships it:
no compiled code) with ``volumeMode absolute``:

* thrust: ``T(U) = thrust_c2 U^2 + thrust_c1 U + thrust_c0`` N along +x (aft: the race leaves the stern),
  spread over the disk's volume, each zone's share its volume's share: a uniform load;
* swirl (``swirl``): the torque of a propeller at advance ratio ``J`` with open-water efficiency
  ``eta0``, ``Q = T D J / (2 pi eta0)`` (from eta0 = J K_T / (2 pi K_Q)), as a tangential force of
  uniform density, right-handed (the race turns clockwise seen from astern), each zone's force
  along the tangent at its mid-angle, scaled so the torque the zones apply is exactly Q.

Source terms are kinematic (N / rho, m^4/s^2 in absolute mode). The thrust coefficients are
fitted so that T equals the 0-deg drag of the hull with the disk running at each speed
(``python -m studies.propulsion``, docs/rans.md "The propeller").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

RHO_SEAWATER = 1025.1627  # kg/m^3 (the paper's Table 3: 100 m, 21.8 C)
MU_SEAWATER = 1.0314e-3  # Pa s
NU_SEAWATER = MU_SEAWATER / RHO_SEAWATER  # 1.0061e-6 m^2/s


@dataclass(frozen=True)
class Propeller:
    """An actuator disk; lengths in metres, thrust coefficients in N/(m/s)^2, N/(m/s) and N (the
    quadratic fitted over the dataset's 0.5-5 m/s; refused where it gives no thrust)."""

    diameter_m: float = 1.25
    hub_diameter_m: float = 0.25
    # transom to the disk's mid-plane: 2 m (1.25 transom heights) puts the thrust deduction of the
    # flat-transom hull at 0.157 (U = 2 m/s, T = D_u); closer, the disk's suction acts on the
    # transom (t 1.2 at 0.3 m, 0.45 at 1.0 m, 0.25 at 1.5 m): docs/rans.md "The propeller"
    gap_m: float = 2.0
    thickness_m: float = 0.3
    thrust_c2: float = 0.0
    thrust_c1: float = 0.0
    thrust_c0: float = 0.0
    swirl: bool = True
    advance_ratio: float = 0.85
    eta0: float = 0.70
    sectors: int = 12
    # the unpropelled hull's 0-deg drag D_u(U) = c2 U^2 + c1 U + c0 (N), fitted with the thrust
    # curve: the thrust deduction t = 1 - D_u / T of each condition's provenance
    unpropelled_c2: float = 0.0
    unpropelled_c1: float = 0.0
    unpropelled_c0: float = 0.0

    def __post_init__(self) -> None:
        if not (
            0 <= self.hub_diameter_m < self.diameter_m and self.thickness_m > 0 and self.gap_m >= 0.5 * self.thickness_m
        ):
            raise ValueError(
                f"Propeller: expected 0 <= hub < diameter, thickness > 0 and gap >= thickness / 2, got {self}"
            )
        if self.sectors < 4:
            raise ValueError(f"Propeller.sectors: expected at least 4, got {self.sectors}")

    def thrust_n(self, speed: float) -> float:
        return self.thrust_c2 * speed**2 + self.thrust_c1 * speed + self.thrust_c0

    def thrust_deduction(self, speed: float) -> float | None:
        """t = 1 - D_u(U) / T(U) at 0 deg; None without a fitted unpropelled curve."""
        d_u = self.unpropelled_c2 * speed**2 + self.unpropelled_c1 * speed + self.unpropelled_c0
        thrust = self.thrust_n(speed)
        return None if d_u <= 0 or thrust <= 0 else 1.0 - d_u / thrust

    def torque_nm(self, speed: float) -> float:
        if not self.swirl:
            return 0.0
        return self.thrust_n(speed) * self.diameter_m * self.advance_ratio / (2 * math.pi * self.eta0)

    def rpm(self, speed: float) -> float:
        """Shaft speed (1/min) at advance ratio J with the free-stream speed as the advance speed."""
        return 60.0 * speed / (self.advance_ratio * self.diameter_m)

    def span_x(self, stern_x: float) -> tuple[float, float]:
        mid = stern_x + self.gap_m
        return mid - 0.5 * self.thickness_m, mid + 0.5 * self.thickness_m


def disk_cells(centres: np.ndarray, prop: Propeller, stern_x: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the cells (n, 3 centres in m) inside the disk, and their azimuth (rad, from +y
    towards +z) for the sector split."""
    x0, x1 = prop.span_x(stern_x)
    r = np.hypot(centres[:, 1], centres[:, 2])
    inside = (
        (centres[:, 0] >= x0) & (centres[:, 0] <= x1) & (r <= 0.5 * prop.diameter_m) & (r >= 0.5 * prop.hub_diameter_m)
    )
    idx = np.flatnonzero(inside)
    return idx, np.arctan2(centres[idx, 2], centres[idx, 1])


@dataclass(frozen=True)
class DiskSources:
    """The disk's zones and their total forces (N) in the case frame: ``zones`` (cell indices per
    sector), ``forces`` (sectors, 3)."""

    zones: list[np.ndarray]
    forces: np.ndarray
    thrust_n: float
    torque_nm: float
    cells: int
    volume_m3: float


def disk_sources(
    centres: np.ndarray, volumes: np.ndarray, prop: Propeller, stern_x: float, speed: float
) -> DiskSources:
    """Split the disk into sectors and load it: a uniform thrust density and, with swirl, a
    tangential density whose torque is exactly ``prop.torque_nm(speed)``."""
    idx, phi = disk_cells(centres, prop, stern_x)
    if idx.size < 2 * prop.sectors:
        raise ValueError(
            f"propeller disk: {idx.size} cells in the disk ({prop.sectors} sectors need at least "
            f"{2 * prop.sectors}); refine the mesh around it"
        )
    width = 2 * math.pi / prop.sectors
    k = np.floor((phi + math.pi) / width).astype(int) % prop.sectors
    mid = -math.pi + (np.arange(prop.sectors) + 0.5) * width
    vol = volumes[idx]
    total = float(vol.sum())
    thrust, torque = prop.thrust_n(speed), prop.torque_nm(speed)
    if prop.thrust_c2 > 0 and thrust <= 0:
        raise ValueError(
            f"propeller: T({speed:g} m/s) = {thrust:.1f} N from the fitted curve; expected a positive thrust "
            "(the curve is fitted over the calibrated speeds: recalibrate with python -m studies.propulsion)"
        )
    r = np.hypot(centres[idx, 1], centres[idx, 2])
    # a force of one direction per zone (the tangent at mid-angle) turns a cell at angle phi by cos(phi - mid)
    lever = float((vol * r * np.cos(phi - mid[k])).sum())
    f_tan = torque / lever if lever > 0 else 0.0  # N per m^3
    forces = np.zeros((prop.sectors, 3))
    zones = []
    for s in range(prop.sectors):
        sel = k == s
        zones.append(idx[sel])
        v = float(vol[sel].sum())
        forces[s, 0] = thrust * v / total
        # right-handed: the race turns clockwise seen from astern, i.e. about -x: tangent (0, sin, -cos)
        forces[s, 1] = f_tan * v * math.sin(mid[s])
        forces[s, 2] = -f_tan * v * math.cos(mid[s])
    return DiskSources(zones, forces, thrust, torque, int(idx.size), total)


def write_cell_zones(poly_mesh: Path, zones: list[np.ndarray], prefix: str = "disk") -> Path:
    """``constant/polyMesh/cellZones`` holding one zone per entry of ``zones`` (ASCII)."""
    parts = [
        f'FoamFile {{ version 2.0; format ascii; class regIOobject; location "constant/polyMesh"; '
        f"object cellZones; }}\n\n{len(zones)}\n("
    ]
    for i, z in enumerate(zones):
        labels = "\n".join(str(int(c)) for c in z)
        parts.append(f"{prefix}{i}\n{{\n    type cellZone;\ncellLabels List<label> {len(z)}\n(\n{labels}\n)\n;\n}}")
    path = Path(poly_mesh) / "cellZones"
    path.write_text("\n".join(parts) + "\n)\n")
    return path


def fv_options_text(sources: DiskSources | None, rho: float, prefix: str = "disk") -> str:
    """The body of ``constant/fvOptions``: one vectorSemiImplicitSource per zone ('' for none)."""
    if sources is None:
        return ""
    blocks = []
    for i, f in enumerate(sources.forces / rho):
        blocks.append(
            f"{prefix}{i}\n{{\n    type vectorSemiImplicitSource;\n    active true;\n    selectionMode cellZone;\n"
            f"    cellZone {prefix}{i};\n    volumeMode absolute;\n"
            f"    injectionRateSuSp {{ U (({f[0]:.8g} {f[1]:.8g} {f[2]:.8g}) 0); }}\n}}"
        )
    return "\n".join(blocks)


CALIBRATION = Path(__file__).with_name("propeller.json")


def calibrated_propeller(path: Path = CALIBRATION, swirl: bool = True) -> Propeller:
    """The shipped propeller whose thrust curve ``python -m studies.propulsion`` fitted; a clear
    error when the file is missing or malformed."""
    import json

    path = Path(path)
    try:
        d = json.loads(path.read_text())["propeller"]
    except FileNotFoundError:
        raise FileNotFoundError(
            f"{path}: no propeller calibration; run python -m studies.propulsion "
            "(or pass --propeller none for the unpropelled hull)"
        ) from None
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(
            f"{path}: field 'propeller' unreadable ({err}); expected the output of studies.propulsion"
        ) from None
    try:
        prop = Propeller(**{**d, "swirl": bool(swirl and d.get("swirl", True))})
    except TypeError as err:
        raise ValueError(f"{path}: field 'propeller': {err}") from None
    if prop.thrust_c2 <= 0:
        raise ValueError(f"{path}: field 'propeller.thrust_c2' is {prop.thrust_c2}; expected a positive thrust curve")
    return prop
