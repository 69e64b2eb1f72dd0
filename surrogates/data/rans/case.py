"""One OpenFOAM case folder per condition, written from the template kept beside this module.

Template files hold ``@@KEY@@`` placeholders (OpenFOAM's own ``$var`` macros stay untouched);
:func:`render` refuses a file that still holds one after filling, so a template and its keys never
drift apart silently.
"""

from __future__ import annotations

import math
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry import DOMAIN_M, Grid, HullGeometry
from .hull_stl import hull_triangles, hull_with_bay_triangles, section_area, write_stl
from .propulsion import NU_SEAWATER, RHO_SEAWATER, Propeller
from .turbulence import use_realizable_ke

TEMPLATE = Path(__file__).with_name("template")
TURBULENCE_MODELS = ("kOmegaSST", "realizableKE")
C_MU = 0.09  # k-epsilon's constant: epsilon = C_mu k omega
NU_WATER = NU_SEAWATER  # m^2/s: seawater at 100 m, 21.8 C (the paper's Table 3)
RHO_WATER = RHO_SEAWATER  # kg/m^3, also the planner's density
TURBULENCE_INTENSITY = 0.01  # inflow k = 1.5 (I U)^2
VISCOSITY_RATIO = 100.0  # inflow nut / nu
BACKGROUND_CELLS = 32  # 4.84 m: levels 1 and 2 are the 64^3 and 128^3 voxels
_PLACEHOLDER = re.compile(r"@@([A-Z0-9_]+)@@")


@dataclass(frozen=True)
class MeshLevels:
    """Octree refinement levels (halvings of the 4.84 m background cell: 3 is 0.61 m)."""

    hull: int  # cells touching the hull (within 0.45 m)
    hull_near: int  # within 1.5 m of the hull
    wake: int  # box 5 m around the hull and the 4 m near-wake cylinders
    far: int  # the 8 m cylinders from bow, midship and stern along the inflow


MESHES = {
    "coarse": MeshLevels(hull=5, hull_near=4, wake=2, far=1),
    "medium": MeshLevels(hull=5, hull_near=4, wake=3, far=2),
    "fine": MeshLevels(hull=5, hull_near=4, wake=4, far=2),
}
DISK_LEVEL = 6  # 0.076 m cells in the disk's ring: about 1,000 cells, 80 per sector


@dataclass(frozen=True)
class LayerBand:
    """Prism layers for the speeds up to ``max_speed`` m/s: the first layer's thickness (m) puts
    the wall cell's centre at y+ 30-300 across the band (docs/rans.md, "Boundary layer")."""

    name: str
    max_speed: float
    first_m: float
    layers: int
    expansion: float


# Measured on the unpropelled hull at 0 deg (area-weighted over the wetted hull, y+ at the wall
# cell's centre): low 6 mm: mean 65 at 0.5 m/s (99.1 % in 30-300), 124 at 1 m/s (97.4 %); mid
# 2.2 mm: 98.3 % in band at 2.5 m/s; high 1.4 mm: sized by the same ratio for 3-5 m/s. Six
# layers of 1.25 keep the stack well under the wall cell (10-12 layers collapsed on the nose and
# taper); with the tet-quality check off (snappyHexMeshDict) 99.5 % of the hull faces extrude
LAYER_BANDS = (
    LayerBand("low", 1.0, 0.006, 6, 1.25),
    LayerBand("mid", 2.5, 0.0022, 6, 1.25),
    LayerBand("high", 1e9, 0.0014, 6, 1.25),
)
HULL_END_LEVEL = 6  # 0.076 m cells within 0.12 m of the nose (x < -8 m) and the taper (x > 6 m)
HULL_ENDS = (-8.0, 6.0)


def layer_band(speed: float) -> LayerBand:
    return next(b for b in LAYER_BANDS if speed <= b.max_speed + 1e-9)


@dataclass(frozen=True)
class CaseSettings:
    """Everything but the condition that decides a case: mesh, residual target, iteration cap,
    the propeller (None: the unpropelled hull) and the prism layers."""

    mesh: str = "medium"
    residual: float = 1e-4  # every initial residual below this = converged
    max_iterations: int = 1000
    procs: int = 1  # MPI ranks per case (serial is faster on 2 cores: docs/rans.md)
    propeller: Propeller | None = None
    layers: bool = True
    force_window: int = 100  # converged also when the drag varies < force_tolerance over this many iterations
    force_tolerance: float = 0.005
    # blockMesh cells per side: every cell size scales by 32 / background_cells (the grid
    # convergence study's systematic refinement; the dataset's mesh is 32)
    background_cells: int = BACKGROUND_CELLS
    # the RAS model: the dataset's kOmegaSST (Spalding's wall function) or the paper's
    # realizableKE with standard wall functions (:func:`use_realizable_ke`)
    turbulence: str = "kOmegaSST"
    # the payload bay cut into the hull's bottom (the dataset keeps it closed: docs/rans.md);
    # its cavity flow recirculates, so an open-bay case is always time-averaged once its forces settle
    bay_open: bool = False

    def __post_init__(self) -> None:
        if self.turbulence not in TURBULENCE_MODELS:
            raise ValueError(f"--turbulence: expected one of {', '.join(TURBULENCE_MODELS)}, got {self.turbulence!r}")
        if self.mesh not in MESHES:
            raise ValueError(f"--mesh: expected one of {sorted(MESHES)}, got {self.mesh!r}")
        if not (0 < self.residual < 1):
            raise ValueError(f"--residual: expected a target in (0, 1), got {self.residual!r}")
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 10:
            raise ValueError(f"--max-iterations: expected a whole number >= 10, got {self.max_iterations!r}")
        if int(self.procs) != self.procs or self.procs < 1:
            raise ValueError(f"--procs: expected a whole number >= 1, got {self.procs!r}")
        if int(self.background_cells) != self.background_cells or not 8 <= self.background_cells <= 256:
            raise ValueError(f"background_cells: expected a whole number in 8..256, got {self.background_cells!r}")


def recorded_settings(case: dict) -> dict:
    """A file's ``metadata.case`` with the settings added since it was written at their defaults
    (``turbulence``, ``background_cells``): a file from before an option existed was built
    with the option's default, so it compares equal to a build that leaves the option alone."""
    from dataclasses import fields

    defaults = {f.name: f.default for f in fields(CaseSettings)}
    return {**{k: v for k, v in defaults.items() if k not in case}, **case}


def inflow_direction(angle_deg: float) -> np.ndarray:
    """Unit vector of the free stream (3,) for heading ``angle_deg``: the water moves towards +y."""
    a = math.radians(angle_deg)
    return np.array([math.cos(a), math.sin(a), 0.0])


def freestream(speed: float) -> dict[str, float]:
    """Inflow turbulence: k (m^2/s^2), omega (1/s), nut (m^2/s) for speed ``speed`` m/s."""
    k = 1.5 * (TURBULENCE_INTENSITY * speed) ** 2
    nut = VISCOSITY_RATIO * NU_WATER
    return {"k": k, "omega": k / nut, "nut": nut}


def _vec(v) -> str:
    return " ".join(f"{float(c):.6g}" for c in v)


def _exit_length(start: np.ndarray, d: np.ndarray, half: float) -> float:
    """Distance from ``start`` along unit ``d`` to the cube's face (the domain exit)."""
    ts = [(math.copysign(half, c) - s) / c for s, c in zip(start, d) if abs(c) > 1e-12]
    return min(t for t in ts if t > 0)


def mesh_values(
    angle: float,
    levels: MeshLevels,
    hull: HullGeometry = HullGeometry(),
    band: LayerBand | None = None,
    propeller: Propeller | None = None,
    background: int = BACKGROUND_CELLS,
) -> dict[str, str]:
    """Placeholder values of blockMeshDict and snappyHexMeshDict for one heading, the layers of
    ``band`` (None: no layers) and the refined ring of ``propeller`` (None: an empty region)."""
    half = 0.5 * DOMAIN_M
    d = inflow_direction(angle)
    bow, mid, stern = (np.array([x, 0.0, 0.0]) for x in (hull.bow_x, 0.0, hull.stern_x))
    ends = {name: p + d * _exit_length(p, d, half) for name, p in (("bow", bow), ("mid", mid), ("stern", stern))}
    pad = 5.0
    lo = np.array([hull.bow_x - pad, -0.5 * hull.beam - pad, -0.5 * hull.depth - pad])
    hi = np.array([hull.stern_x + pad, 0.5 * hull.beam + pad, 0.5 * hull.depth + pad])
    # the level-1 box reaches the exit faces on the wake side (+x, and +y for a deflected wake)
    ob_lo, ob_hi = np.array([-40.0, -30.0, -20.0]), np.array([half, half, 20.0])
    return {
        "X0": f"{-half:g}",
        "Y0": f"{-half:g}",
        "Z0": f"{-half:g}",
        "X1": f"{half:g}",
        "Y1": f"{half:g}",
        "Z1": f"{half:g}",
        "CELLS": str(int(background)),
        "HB_MIN": _vec(lo),
        "HB_MAX": _vec(hi),
        "BOW": _vec(bow),
        "MID": _vec(mid),
        "STERN": _vec(stern),
        "BOW_END": _vec(ends["bow"]),
        "MID_END": _vec(ends["mid"]),
        "WAKE_END": _vec(ends["stern"]),
        "WAKE_R": "4",
        "FAR_R": "8",
        "OB_MIN": _vec(ob_lo),
        "OB_MAX": _vec(ob_hi),
        "HULL_LEVEL": str(levels.hull),
        "HULL_NEAR_LEVEL": str(levels.hull_near),
        "HULL_END_LEVEL": str(HULL_END_LEVEL if band is not None else levels.hull),
        "WAKE_LEVEL": str(levels.wake),
        "FAR_LEVEL": str(levels.far),
        # a point in the water, off every cell face and refinement boundary
        "INSIDE": "50.1234 -60.4321 30.5678",
        **_layer_values(band),
        **_disk_values(propeller, hull, levels.wake, background),
    }


def _layer_values(band: LayerBand | None) -> dict[str, str]:
    if band is None:
        return {
            "ADD_LAYERS": "false",
            "N_LAYERS": "0",
            "FIRST_LAYER": "0.001",
            "EXPANSION": "1.0",
            "MIN_LAYER": "0.0001",
        }
    return {
        "ADD_LAYERS": "true",
        "N_LAYERS": str(band.layers),
        "FIRST_LAYER": f"{band.first_m:g}",
        "EXPANSION": f"{band.expansion:g}",
        "MIN_LAYER": f"{0.25 * band.first_m:g}",
    }


def _disk_values(
    prop: Propeller | None, hull: HullGeometry, wake_level: int = 3, background: int = BACKGROUND_CELLS
) -> dict[str, str]:
    if prop is None:  # a zero-volume region far from the hull marks no cell
        return {"DISK_P1": "70 70 70", "DISK_P2": "70.001 70 70", "DISK_R": "0.0001", "DISK_LEVEL": "1"}
    x0, x1 = prop.span_x(hull.stern_x)
    pad = 0.15  # one level-5 cell around the disk, so the ring sits in uniform level-6 cells
    if background < BACKGROUND_CELLS:
        # a region refines the cells whose centres it holds: on a coarser background the wake's
        # cells are wider than the 0.6 m region and none was marked (the grid study's 18^3: no
        # disk cells); 0.6 of such a cell either side holds one at any alignment
        pad = max(pad, 0.6 * DOMAIN_M / background / 2**wake_level)
    return {
        "DISK_P1": _vec((x0 - pad, 0, 0)),
        "DISK_P2": _vec((x1 + pad, 0, 0)),
        "DISK_R": f"{0.5 * prop.diameter_m + pad:g}",
        "DISK_LEVEL": str(DISK_LEVEL),
    }


def flow_values(
    speed: float, angle: float, settings: CaseSettings, hull: HullGeometry = HullGeometry()
) -> dict[str, str]:
    """Placeholder values of the solver dictionaries and the initial fields for one condition."""
    d = inflow_direction(angle)
    lift = np.array([-d[1], d[0], 0.0])  # in the horizontal plane, normal to the inflow
    fs = freestream(speed)
    u = d * speed
    return {
        "END_TIME": str(int(settings.max_iterations)),
        "RESIDUAL": f"{settings.residual:g}",
        "SPEED": f"{speed:g}",
        "DRAG_DIR": _vec(d),
        "LIFT_DIR": _vec(lift),
        "LREF": f"{hull.length:g}",
        "AREF": f"{section_area(hull):.6g}",
        "PROCS": str(int(settings.procs)),
        "NU": f"{NU_WATER:.6g}",
        "RHO": f"{RHO_WATER:.7g}",
        "FV_OPTIONS": "",
        "U_VEC": _vec(u),
        "K_INF": f"{fs['k']:.6g}",
        "OMEGA_INF": f"{fs['omega']:.6g}",
        "NUT_INF": f"{fs['nut']:.6g}",
        "U_INTERNAL": f"uniform ({_vec(u)})",
        "P_INTERNAL": "uniform 0",
        "K_INTERNAL": f"uniform {fs['k']:.6g}",
        "OMEGA_INTERNAL": f"uniform {fs['omega']:.6g}",
        "NUT_INTERNAL": f"uniform {fs['nut']:.6g}",
    }


def render(text: str, values: dict[str, str], name: str) -> str:
    """``text`` with every ``@@KEY@@`` replaced; a key without a value is an error naming ``name``."""
    missing = sorted(set(_PLACEHOLDER.findall(text)) - set(values))
    if missing:
        raise KeyError(f"template {name}: no value for {', '.join(missing)}")
    return _PLACEHOLDER.sub(lambda m: values[m.group(1)], text)


def write_template(case: Path, values: dict[str, str], parts: tuple[str, ...]) -> None:
    """Render the template files under ``parts`` (e.g. ``("system", "0")``) into ``case``."""
    for part in parts:
        for src in sorted((TEMPLATE / part).iterdir()):
            dst = case / part / src.name
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_text(render(src.read_text(), values, f"{part}/{src.name}"))


def case_mesh_values(angle: float, speed: float, settings: CaseSettings, hull: HullGeometry) -> dict[str, str]:
    band = layer_band(speed) if settings.layers else None
    return mesh_values(angle, MESHES[settings.mesh], hull, band, settings.propeller, settings.background_cells)


def write_mesh_case(
    case: Path, angle: float, settings: CaseSettings, hull: HullGeometry = HullGeometry(), speed: float = 1.0
) -> Path:
    """A case folder that meshes heading ``angle`` for the layer band of ``speed`` (system/ and
    the hull STL); returns it."""
    case = Path(case)
    values = {**flow_values(1.0, angle, settings, hull), **case_mesh_values(angle, speed, settings, hull)}
    write_template(case, values, ("system", "constant"))
    tri = case / "constant" / "triSurface"
    tri.mkdir(parents=True, exist_ok=True)
    surface = hull_with_bay_triangles(hull) if settings.bay_open else hull_triangles(hull)
    write_stl(tri / "hull.stl", surface)
    x = surface.mean(axis=1)[:, 0]
    write_stl(tri / "hullEnds.stl", surface[(x < HULL_ENDS[0]) | (x > HULL_ENDS[1])], name="hullEnds")
    return case


def write_flow_case(
    case: Path, mesh_case: Path, speed: float, angle: float, settings: CaseSettings, hull: HullGeometry = HullGeometry()
) -> Path:
    """A solver case for (``speed`` m/s, ``angle`` deg) on the mesh of ``mesh_case``."""
    case = Path(case)
    values = {**flow_values(speed, angle, settings, hull), **case_mesh_values(angle, speed, settings, hull)}
    write_template(case, values, ("system", "constant", "0"))
    if settings.turbulence == "realizableKE":
        use_realizable_ke(case, inflow_epsilon(speed))
    src = Path(mesh_case) / "constant" / "polyMesh"
    dst = case / "constant" / "polyMesh"
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    return case


def inflow_epsilon(speed: float) -> float:
    """k-epsilon's inflow dissipation (m^2/s^3) of the same inflow turbulence as kOmegaSST's:
    epsilon = C_mu k omega."""
    fs = freestream(speed)
    return C_MU * fs["k"] * fs["omega"]


def voxel_grids(resolutions) -> list[Grid]:
    """The planning grids the cells are averaged into (the 155 m cube, hull centred)."""
    return [Grid(int(r)) for r in resolutions]
