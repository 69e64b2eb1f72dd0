"""Where a new condition starts from and what a solved case keeps: the nearest solved speed of
the same heading and identity, its fields scaled by the speed ratio (a Reynolds-similar start)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..ranges import condition_key
from .conditions import _fmt
from .records import CaseRecordError, mismatch, read_record
from .solver import latest_time

# the fields a solution keeps (a case has omega or epsilon, by its turbulence model)
SOLUTION_FIELDS = ("U", "p", "k", "omega", "epsilon", "nut")


def nearest_solution(root: Path, speed: float, angle: float, identity: dict) -> tuple[Path, float] | None:
    """The kept solution of the closest solved speed of this heading and identity, or None."""
    best = None
    for prov in root.glob(f"U*_A{_fmt(condition_key(1.0, angle)[1])}/provenance.json"):
        try:
            p = read_record(prov)
        except (CaseRecordError, OSError):
            continue
        sol = prov.parent / "solution"
        if (
            p["converged"]
            and mismatch(restart_key(p["identity"]), restart_key(identity)) is None
            and (sol / "U").exists()
        ):
            d = abs(math.log(p["speed"] / speed))
            if d > 0 and (best is None or d < best[0]):
                best = (d, sol, float(p["speed"]))
    return None if best is None else (best[1], best[2])


def restart_key(identity: dict) -> dict:
    """What a solution to restart from must share with the case: everything but the disk's
    loading (a start field of another thrust converges to the same solution, only sooner)."""
    prop = identity.get("propeller") if isinstance(identity, dict) else None
    if not isinstance(prop, dict):
        return identity
    loading = ("thrust_c2", "thrust_c1", "thrust_c0", "unpropelled_c2", "unpropelled_c1", "unpropelled_c0")
    return {**identity, "propeller": {k: v for k, v in prop.items() if k not in loading}}


def restart_fields(case: Path, solution: Path, ratio: float) -> None:
    """Initial fields of ``case`` from a solved speed's, scaled: U and omega by the speed ratio,
    p and k by its square, nut by it (a Reynolds-similar start; the boundaries keep the template's)."""
    from foamlib import FoamFieldFile

    powers = {"U": 1, "p": 2, "k": 2, "omega": 1, "epsilon": 3, "nut": 1}
    for name, power in powers.items():
        if not (case / "0" / name).exists():
            continue
        values = np.asarray(FoamFieldFile(solution / name).internal_field, dtype=np.float64) * ratio**power
        FoamFieldFile(case / "0" / name).internal_field = values


def keep_solution(case: Path) -> None:
    sol = case / "solution"
    sol.mkdir(exist_ok=True)
    last = latest_time(case)
    for name in SOLUTION_FIELDS:
        if (last / name).exists():
            shutil.copy2(last / name, sol / name)
    if (last / "yPlus").exists():  # small (one value per wall face): kept for the wall's checks
        shutil.copy2(last / "yPlus", sol / "yPlus")
