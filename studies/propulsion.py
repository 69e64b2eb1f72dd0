"""The propeller's thrust curve: thrust = drag of the propelled hull at 0 deg, per speed, fitted.

    python -m studies.propulsion [--speeds 0.5,2,3.5,5] [--gap 2.0] [--mesh medium]
        [--cases outputs/propulsion] [--out surrogates/data/rans/propeller.json] [--workers 2]

At each speed U (heading 0, the dataset's case otherwise): the unpropelled hull's drag D_u; the
propelled hull's drag D(T) at T = D_u; then T is moved along the line through the last two
solves, D(T) = D_1 + s (T - T_1), to its fixed point T = D(T) until |T / D - 1| <= 0.02 (two or
three solves). The thrust deduction is t = 1 - D_u / T. The curve T(U) = c2 U^2 + c1 U + c0 is
least-squares (relative error) through the self-propulsion points and written with every solve to ``--out``
(JSON); the dataset build reads it (``--propeller calibrated``).

Speeds can run as separate processes (one core each), each with its own ``--out``; then
``--merge a.json,b.json,c.json --out surrogates/data/rans/propeller.json`` fits the curve through
all their points.

``--gaps 1.0,1.5,2.0 --speeds 2`` instead reports t at T = D_u for each disk position (the
placement study of docs/rans.md "The propeller"), writing nothing.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from surrogates.cli import run_cli
from surrogates.data.ranges import parse_range
from surrogates.data.rans.build import run_conditions
from surrogates.data.rans.case import CaseSettings
from surrogates.data.rans.propulsion import CALIBRATION, Propeller

TOLERANCE = 0.02  # |T / D - 1| at self-propulsion (the dataset's acceptance)


def _drag(cases: Path, settings: CaseSettings, speed: float, workers: int = 1) -> dict:
    """Solve (speed, 0 deg) under ``settings`` in ``cases`` (meshes shared through ``cases/..``)
    and return its record; raises when it did not converge."""
    res = run_conditions(cases, [(speed, 0.0)], settings, workers=workers, progress=False, resolutions=(64,))
    rec = res.records.get((speed, 0.0))
    if not isinstance(rec, dict) or not rec.get("converged"):
        why = rec.get("failure") if isinstance(rec, dict) else rec
        raise RuntimeError(f"{cases}: U={speed:g} m/s, 0 deg did not converge: {why}")
    return rec


def _share_meshes(src: Path, dst: Path) -> None:
    """Copy the finished meshes of ``src`` into ``dst`` (same mesh identity: reused, not rebuilt)."""
    for m in src.glob("mesh_A*"):
        if m.is_dir() and (m / "mesh.json").exists() and not (dst / m.name).exists():
            dst.mkdir(parents=True, exist_ok=True)
            shutil.copytree(m, dst / m.name)


def self_propulsion(root: Path, base: CaseSettings, prop: Propeller, speed: float, say=print) -> dict:
    """The self-propulsion point at ``speed``: unpropelled drag, thrust, propelled drag, t."""
    t0 = time.perf_counter()
    mesh = base.mesh
    unprop = _drag(root / "unpropelled", replace(base, propeller=None), speed)
    d_u = unprop["drag_n"]
    trials = []
    thrust = d_u
    for k in range(5):
        trial = replace(prop, thrust_c2=thrust / speed**2, thrust_c1=0.0, thrust_c0=0.0)
        # trial k of every speed in one folder: a speed starts from the nearest solved one
        # there (same band's mesh; the restart ignores the thrust), which the fast speeds need
        where = root / f"trial{k}"
        if k:
            _share_meshes(root / "trial0" / mesh, where / mesh)
        rec = _drag(where, replace(base, propeller=trial), speed)
        trials.append(
            {
                "thrust_n": thrust,
                "drag_n": rec["drag_n"],
                "iterations": rec["iterations"],
                "convergence": rec.get("convergence"),
                "wall_s": rec.get("wall_s"),
                "yplus_mean": rec.get("yplus_mean"),
                "yplus_in_band": rec.get("yplus_in_band"),
            }
        )
        say(f"U={speed:g} m/s: T={thrust:.1f} N -> hull drag {rec['drag_n']:.1f} N (unpropelled {d_u:.1f} N)")
        if abs(thrust / rec["drag_n"] - 1) <= TOLERANCE:
            break
        if len(trials) == 1:
            slope = (rec["drag_n"] - d_u) / thrust  # the thrust deduction of the first trial
            thrust = d_u / (1 - slope)
        else:
            (t1, d1), (t2, d2) = ((t["thrust_n"], t["drag_n"]) for t in trials[-2:])
            slope = (d2 - d1) / (t2 - t1)
            thrust = (d1 - slope * t1) / (1 - slope)
    last = trials[-1]
    return {
        "speed": speed,
        "drag_unpropelled_n": d_u,
        "thrust_n": last["thrust_n"],
        "drag_n": last["drag_n"],
        "thrust_over_drag": last["thrust_n"] / last["drag_n"],
        "thrust_deduction": 1 - d_u / last["thrust_n"],
        "trials": trials,
        "unpropelled_iterations": unprop["iterations"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def fit_thrust(points: list[dict], key: str = "thrust_n") -> tuple[float, float, float]:
    """c2, c1, c0 of T(U) = c2 U^2 + c1 U + c0 through the self-propulsion points (``key``:
    ``drag_unpropelled_n`` fits the unpropelled drag the same way), least squares in the
    relative error: every speed's thrust within its share, not the fastest's in newtons (an
    unweighted fit missed 0.5 m/s by 15 %; without c0 the best relative fit is 3 % out at 1 m/s).
    Fewer points than terms drop c0, then c1."""
    u = np.array([p["speed"] for p in points], dtype=float)
    t = np.array([p[key] for p in points], dtype=float)
    cols = [u**2, u, np.ones_like(u)][: max(1, min(3, len(u)))]
    a = np.stack(cols, axis=1) / t[:, None]
    coef, *_ = np.linalg.lstsq(a, np.ones_like(t), rcond=None)
    coef = list(coef) + [0.0] * (3 - len(coef))
    return float(coef[0]), float(coef[1]), float(coef[2])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.propulsion", description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", default="0.5,2,3.5,5")
    ap.add_argument("--gap", type=float, default=Propeller().gap_m, help="transom to the disk's mid-plane (m)")
    ap.add_argument("--gaps", default=None, help="placement study: t at T = unpropelled drag for each gap")
    ap.add_argument("--mesh", default="medium")
    ap.add_argument("--cases", default="outputs/propulsion")
    ap.add_argument("--out", default=str(CALIBRATION))
    ap.add_argument("--no-swirl", action="store_true")
    ap.add_argument("--merge", default=None, help="fit the points of these earlier --out files (comma-separated)")
    a = ap.parse_args(argv)
    return run_cli(lambda: _run(a), "python -m studies.propulsion")


def _run(a) -> int:
    speeds = [float(s) for s in parse_range(a.speeds, "speeds")]
    base = CaseSettings(mesh=a.mesh)
    root = Path(a.cases)
    if a.gaps:
        for gap in parse_range(a.gaps, "gaps"):
            prop = Propeller(gap_m=float(gap), swirl=not a.no_swirl)
            for s in speeds:
                d_u = _drag(root / "unpropelled", replace(base, propeller=None), s)["drag_n"]
                trial = replace(prop, thrust_c2=d_u / s**2)
                rec = _drag(root / f"gap{gap:g}_U{s:g}", replace(base, propeller=trial), s)
                t = (rec["drag_n"] - d_u) / d_u
                print(
                    f"gap {gap:g} m, U={s:g} m/s: unpropelled {d_u:.1f} N, with T = {d_u:.1f} N the hull's drag is "
                    f"{rec['drag_n']:.1f} N: thrust deduction {t:.3f}"
                )
        return 0
    prop = Propeller(gap_m=a.gap, swirl=not a.no_swirl)
    command = f"python -m studies.propulsion --speeds {a.speeds} --gap {a.gap:g} --mesh {a.mesh}" + (
        " --no-swirl" if a.no_swirl else ""
    )
    if a.merge:
        parts = [json.loads(Path(f).read_text()) for f in a.merge.split(",")]
        points = sorted((p for d in parts for p in d["points"]), key=lambda p: p["speed"])
        prop = Propeller(**parts[0]["propeller"])
        command = "; ".join(d["command"] for d in parts) + f"; python -m studies.propulsion --merge {a.merge}"
    else:
        points = [self_propulsion(root, base, prop, s) for s in speeds]
    c2, c1, c0 = fit_thrust(points)
    d2, d1, d0 = fit_thrust(points, "drag_unpropelled_n")
    fitted = replace(
        prop,
        thrust_c2=round(c2, 4),
        thrust_c1=round(c1, 4),
        thrust_c0=round(c0, 4),
        unpropelled_c2=round(d2, 4),
        unpropelled_c1=round(d1, 4),
        unpropelled_c0=round(d0, 4),
    )
    for p in points:
        p["fit_n"] = fitted.thrust_n(p["speed"])
    out = {
        "propeller": asdict(fitted),
        "points": points,
        "mesh": a.mesh,
        "heading_deg": 0.0,
        "rule": f"T = D at 0 deg within {TOLERANCE:.0%}; T(U) = c2 U^2 + c1 U + c0, least squares "
        "in the relative error; "
        "the unpropelled drag D_u(U) fitted the same way (thrust deduction t = 1 - D_u / T)",
        "command": command,
    }
    Path(a.out).write_text(json.dumps(out, indent=1))
    for p in points:
        print(
            f"U={p['speed']:g} m/s: T {p['thrust_n']:.1f} N, D {p['drag_n']:.1f} N, T/D {p['thrust_over_drag']:.3f}, "
            f"unpropelled {p['drag_unpropelled_n']:.1f} N, t = {p['thrust_deduction']:.3f}, fit {p['fit_n']:.1f} N"
        )
    print(f"wrote {a.out}: T(U) = {c2:.3f} U^2 + {c1:.3f} U + {c0:.3f} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
