#!/usr/bin/env python3
"""A stand-in for the OpenFOAM tools the RANS build runs, for tests without OpenFOAM.

Called by the name of the tool (a link per tool in a folder put first on PATH). It writes what
the build reads, from the case's own dictionaries: ``simpleFoam`` iterates towards the residual
target of ``system/fvSolution`` (a residual of 1e-2 * 0.7^i), writes solverInfo, forceCoeffs and
the last time folder; ``postProcess`` writes the cell centres, volumes and grad(U) of a 16^3
lattice over the case's block. Behaviour from the environment:

    FAKE_FOAM_SLEEP    seconds per iteration (a solve to interrupt)
    FAKE_FOAM_PIDS     a folder: each solver writes <pid> there while it runs
    FAKE_FOAM_FAIL     "<tool>:<exit code>", e.g. "simpleFoam:1" or "blockMesh:1"; "<tool>:KILL"
                       kills the tool with SIGKILL (as the OOM killer would)
    FAKE_FOAM_LOG      a file: one line "<tool> <case folder name>" appended per run
    FAKE_FOAM_SPEED    a factor on the solved velocity (a solve of another speed)
"""

import os
import re
import signal
import sys
import time
from pathlib import Path

tool = Path(sys.argv[0]).name
args = sys.argv[1:]
case = Path.cwd()


def fail_if_asked():
    want = os.environ.get("FAKE_FOAM_FAIL", "")
    if want == f"{tool}:KILL":
        os.kill(os.getpid(), signal.SIGKILL)
    if want.split(":")[0] == tool:
        print(f"--> FOAM FATAL ERROR: asked to fail ({want})")
        sys.exit(int(want.split(":")[1]))


def header(cls, obj):
    return f"FoamFile {{ version 2.0; format ascii; class {cls}; object {obj}; }}\n"


def uniform(path, cls, value, dims="[0 1 -1 0 0 0 0]"):
    path.write_text(
        header(cls, path.name) + f"dimensions {dims};\ninternalField uniform {value};\n"
        'boundaryField { ".*" { type calculated; value uniform ' + value + "; } }\n"
    )


if "-help" in args:
    print("Using: OpenFOAM-v1912 (1912) - visit www.openfoam.com\nBuild: _fake patch=0")
    sys.exit(0)
if os.environ.get("FAKE_FOAM_LOG"):
    with open(os.environ["FAKE_FOAM_LOG"], "a") as fh:
        fh.write(f"{tool} {case.name}\n")
fail_if_asked()

if tool == "blockMesh":
    (case / "constant" / "polyMesh").mkdir(parents=True, exist_ok=True)
    (case / "constant" / "polyMesh" / "points").write_text("fake mesh\n")
elif tool == "checkMesh":
    print(
        "    cells:            4096\nMesh non-orthogonality Max: 30.0 average: 5.0\nMax skewness = 1.5 OK.\n\nMesh OK."
    )
elif tool == "simpleFoam":
    pids = os.environ.get("FAKE_FOAM_PIDS")
    if pids:
        Path(pids).mkdir(parents=True, exist_ok=True)
        (Path(pids) / str(os.getpid())).write_text(str(case))
    ctrl = (case / "system" / "controlDict").read_text()
    end = int(re.search(r"^endTime\s+(\d+);", ctrl, re.M).group(1))
    target = float(
        re.search(r"residualControl \{ p ([\d.eE+-]+);", (case / "system" / "fvSolution").read_text()).group(1)
    )
    u = re.search(r"freestreamValue uniform \(([^)]*)\)", (case / "0" / "U").read_text()).group(1).split()
    u = [float(v) * float(os.environ.get("FAKE_FOAM_SPEED", "1")) for v in u]
    info = case / "postProcessing" / "solverInfo" / "0"
    coef = case / "postProcessing" / "forceCoeffs" / "0"
    info.mkdir(parents=True, exist_ok=True)
    coef.mkdir(parents=True, exist_ok=True)
    rows, crow = [], []
    sleep = float(os.environ.get("FAKE_FOAM_SLEEP", "0"))
    it = 0
    for it in range(1, end + 1):
        r = 1e-2 * 0.7**it
        rows.append(
            f"{it} s {r:.4e} 0 1 {r:.4e} 0 1 {r:.4e} 0 1 false G {r:.4e} 0 1 false s {r:.4e} "
            f"0 1 false s {r:.4e} 0 1 false"
        )
        (info / "solverInfo.dat").write_text(
            "# Solver information\n# Time U_solver Ux_initial Ux_final Ux_iters Uy_initial "
            "Uy_final Uy_iters Uz_initial "
            "Uz_final Uz_iters U_converged p_solver p_initial p_final p_iters p_converged k_solver k_initial k_final "
            "k_iters k_converged omega_solver omega_initial omega_final omega_iters omega_converged\n"
            + "\n".join(rows)
            + "\n"
        )
        crow.append(f"{it} 0.01 0.17 0.001 0 0")
        if sleep:
            time.sleep(sleep)
        if r < target:
            break
    (coef / "coefficient.dat").write_text("# Time Cm Cd Cl Cl(f) Cl(r)\n" + "\n".join(crow) + "\n")
    t = case / str(it)
    t.mkdir(exist_ok=True)
    uniform(t / "U", "volVectorField", f"({u[0]:g} {u[1]:g} {u[2]:g})")
    for name in ("p", "k", "omega", "nut"):
        uniform(t / name, "volScalarField", "0.001", "[0 2 -2 0 0 0 0]")
    if pids:
        (Path(pids) / str(os.getpid())).unlink()
elif tool == "postProcess":
    times = [p for p in case.iterdir() if p.is_dir() and p.name.isdigit() and p.name != "0"]
    t = case / "0" if "-time" in args else max(times, key=lambda p: int(p.name))
    n, half = 16, 77.5
    h = 2 * half / n
    pts = [
        ((i + 0.5) * h - half, (j + 0.5) * h - half, (k + 0.5) * h - half)
        for i in range(n)
        for j in range(n)
        for k in range(n)
    ]
    # and 0.1 m cells behind the stern, where a propeller disk's ring is cut (they overlap the
    # lattice: volumes are not a partition here, which no reader of this fake relies on)
    fine = [
        (11.05 + 0.1 * i, -0.65 + 0.1 * j, -0.65 + 0.1 * k) for i in range(11) for j in range(14) for k in range(14)
    ]
    body = "\n".join(f"({x:g} {y:g} {z:g})" for x, y, z in pts)
    (t / "C").write_text(
        header("volVectorField", "C") + f"dimensions [0 1 0 0 0 0 0];\ninternalField nonuniform List<vector>\n"
        f"{len(pts)}\n(\n{body}\n)\n;\nboundaryField {{ }}\n"
    )
    m = re.search(r"internalField\s+uniform\s+\(([^)]*)\)", (t / "U").read_text()) if (t / "U").exists() else None
    u = m.group(1) if m else None  # a kept solution is already one vector per cell
    if u is not None:
        (t / "U").write_text(
            header("volVectorField", "U") + f"dimensions [0 1 -1 0 0 0 0];\ninternalField nonuniform List<vector>\n"
            f"{len(pts)}\n(\n" + "\n".join(f"({u})" for _ in pts) + "\n)\n;\nboundaryField { }\n"
        )
    if "-time" in args:  # the mesh's own cells, for the disk's zones
        pts = pts + fine
        body = "\n".join(f"({x:g} {y:g} {z:g})" for x, y, z in pts)
        (t / "C").write_text(
            header("volVectorField", "C") + f"dimensions [0 1 0 0 0 0 0];\ninternalField nonuniform List<vector>\n"
            f"{len(pts)}\n(\n{body}\n)\n;\nboundaryField {{ }}\n"
        )
        vols = [h**3] * (n**3) + [1e-3] * len(fine)
        (t / "V").write_text(
            header("volScalarField::Internal", "V")
            + "dimensions [0 3 0 0 0 0 0];\ninternalField nonuniform List<scalar>\n"
            f"{len(vols)}\n(\n" + "\n".join(f"{v:g}" for v in vols) + "\n)\n;\n"
        )
        sys.exit(0)
    uniform(t / "V", "volScalarField::Internal", f"{h**3:g}", "[0 3 0 0 0 0 0]")
    uniform(t / "grad(U)", "volTensorField", "(0 0 0 0 0 0 0 0 0)", "[0 0 -1 0 0 0 0]")
