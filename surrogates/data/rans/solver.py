"""Runs the OpenFOAM steps of one case and reads what they wrote; every failure is one line.

The commands are argument lists (never shell strings) run in the case folder with the
environment Debian's OpenFOAM needs (``WM_PROJECT_DIR``; MPI allowed as root), each with its log
``log.<tool>`` in the case. Fields are read with foamlib.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...cli import ExternalToolError
from .processes import MachineFault, killed_from_outside, run_child, signal_name

OPENFOAM_DIR = "/usr/share/openfoam"
INSTALL_HINT = "install it with `make openfoam` (Debian: apt-get install -y openfoam)"
TOOLS = ("blockMesh", "snappyHexMesh", "checkMesh", "simpleFoam", "postProcess", "decomposePar", "reconstructPar")


class OpenFOAMError(ExternalToolError):
    """A missing solver, a failed step, a bad mesh or an unconverged case; the message is one line
    naming the case and the step."""


class SolveTimeout(OpenFOAMError):
    """A step ran past ``--timeout``: the case is left unfinished (solved again on the next run)."""


def openfoam_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", OPENFOAM_DIR)
    env.update(
        OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_btl_vader_single_copy_mechanism="none"
    )
    return env


def require_openfoam(tools=TOOLS) -> str:
    """The OpenFOAM version string (e.g. ``v1912``); OpenFOAMError when a tool is missing."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        raise OpenFOAMError(f"OpenFOAM not found ({', '.join(missing)} not on PATH): {INSTALL_HINT}")
    if not Path(openfoam_env()["WM_PROJECT_DIR"], "etc", "controlDict").exists():
        raise OpenFOAMError(
            "OpenFOAM etc/controlDict not found under "
            f"WM_PROJECT_DIR={openfoam_env()['WM_PROJECT_DIR']}: {INSTALL_HINT}"
        )
    return openfoam_version()


def openfoam_version() -> str:
    out = subprocess.run(["simpleFoam", "-help"], capture_output=True, text=True, env=openfoam_env(), timeout=60)
    text = out.stdout + out.stderr
    m = re.search(r"OpenFOAM-v?(\d+)|OpenFOAM-\S*\s*\((\d+)\)|OPENFOAM=(\d+)", text)
    if m is None:
        return "unknown"
    num = next(g for g in m.groups() if g)
    patch = re.search(r"patch=(\d+)", text)
    return f"v{num}" + (f"-patch{patch.group(1)}" if patch else "")


def run_step(case: Path, tool: str, *args: str, procs: int = 1, timeout: float | None = None, monitor=None) -> float:
    """Run ``tool args`` in ``case`` (under mpirun with ``procs`` > 1); returns wall seconds.

    A failure of the case is an :class:`OpenFOAMError`; a tool killed from outside or a full disk
    is a :class:`~.processes.MachineFault` (the build stops, nothing is recorded); a run past
    ``timeout`` is a :class:`SolveTimeout`. The log is kept in the case folder and named.
    ``monitor`` (a callable, polled every few seconds while the tool runs) returning True asks
    the solver to write its state and stop (``stopAt writeNow`` in the case's controlDict)."""
    cmd = [tool, *args]
    if procs > 1:
        cmd = [
            "mpirun",
            "-np",
            str(procs),
            "--allow-run-as-root",
            "--bind-to",
            "none",
            "--oversubscribe",
            *cmd,
            "-parallel",
        ]
    log = Path(case) / f"log.{tool}"
    t0 = time.perf_counter()
    try:
        stop = None if monitor is None else (lambda: monitor() and request_stop(Path(case)))
        rc = run_child(cmd, Path(case), log, openfoam_env(), timeout, poll=stop)
    except FileNotFoundError:
        raise OpenFOAMError(f"{case}: {tool} not found: {INSTALL_HINT}") from None
    except subprocess.TimeoutExpired:
        raise SolveTimeout(f"{case}: {tool} ran past --timeout {timeout:g} s (log: {log})") from None
    if rc != 0:
        if disk_full(case, log):
            raise MachineFault(
                f"{case}: {tool} failed: no space left on device ({free_mib(case):.0f} MiB free; log: {log})"
            )
        if killed_from_outside(rc):
            raise MachineFault(
                f"{case}: {tool} was killed by {signal_name(rc)} from outside the build "
                f"(out of memory, or ended by hand?); nothing recorded for the condition (log: {log})"
            )
        why = f"killed by {signal_name(rc)}" if signal_name(rc) else f"failed with exit {rc}"
        raise OpenFOAMError(f"{case}: {tool} {why}: {_last_error(log)} (log: {log})")
    return time.perf_counter() - t0


LOW_SPACE_MIB = 64.0  # less than a case needs (70-80 MB): a failed step is the disk's fault


def free_mib(path: Path) -> float:
    try:
        return shutil.disk_usage(path).free / 2**20
    except OSError:
        return float("nan")


def disk_full(case: Path, log: Path | None = None) -> bool:
    """Whether a failed step in ``case`` is explained by the disk: little space left or ENOSPC in its log."""
    if free_mib(case) < LOW_SPACE_MIB:
        return True
    try:
        return log is not None and "No space left on device" in Path(log).read_text(errors="replace")
    except OSError:
        return False


def _last_error(log: Path) -> str:
    text = log.read_text(errors="replace").splitlines()
    if any("sigFpe" in line for line in text):
        last = next((line.strip() for line in reversed(text) if line.startswith("Time = ")), "Time = ?")
        return f"floating point exception at {last.lower()} (the solution diverged)"
    for i, line in enumerate(text):
        if "FOAM FATAL" in line or "FOAM parallel run exiting" in line:
            rest = " ".join(s.strip() for s in text[i + 1 : i + 6] if s.strip())
            return f"{line.strip()} {rest}"[:300]
    tail = [s.strip() for s in text[-3:] if s.strip()]
    return (" | ".join(tail) or "no output")[:300]


def check_mesh(case: Path) -> dict:
    """Run checkMesh; returns cells and quality figures, OpenFOAMError when it fails a check."""
    run_step(case, "checkMesh")
    text = (Path(case) / "log.checkMesh").read_text(errors="replace")
    if "Mesh OK." not in text:
        fails = re.findall(r"\*\*\*(.+)", text)
        raise OpenFOAMError(
            f"{case}: checkMesh failed: {'; '.join(s.strip() for s in fails)[:300] or 'no Mesh OK line'}"
        )
    cells = int(re.search(r"^\s*cells:\s+(\d+)", text, re.M).group(1))
    non_orth = re.search(r"Mesh non-orthogonality Max:\s*([\d.eE+-]+)", text)
    skew = re.search(r"Max skewness = ([\d.eE+-]+)", text)
    return {
        "cells": cells,
        "max_non_orthogonality_deg": float(non_orth.group(1)) if non_orth else None,
        "max_skewness": float(skew.group(1)) if skew else None,
    }


def request_stop(case: Path) -> bool:
    """Ask a running solver to write and stop at its next iteration (it re-reads controlDict)."""
    ctrl = Path(case) / "system" / "controlDict"
    text = ctrl.read_text()
    if "stopAt          writeNow;" in text:
        return True
    tmp = ctrl.with_name(".controlDict.stop")
    tmp.write_text(re.sub(r"^stopAt\s+\w+;", "stopAt          writeNow;", text, flags=re.M))
    os.replace(tmp, ctrl)
    return True


FORCE_RESIDUAL_CAP = 1e-3  # a force-converged run still has every initial residual below this


def force_variation(case: Path, window: int) -> float:
    """(max - min) / |mean| of the drag coefficient over the last ``window`` iterations (inf when
    fewer have run)."""
    try:
        names, rows = read_table(_single(Path(case) / "postProcessing" / "forceCoeffs", "coefficient.dat"))
    except (OpenFOAMError, OSError):
        return float("inf")
    if len(rows) < window:
        return float("inf")
    col = names.index("Cd")
    cd = np.array([float(r[col]) for r in rows[-window:]])
    mean = abs(float(cd.mean()))
    return float((cd.max() - cd.min()) / mean) if mean > 0 else float("inf")


def forces_settled(case: Path, window: int, tolerance: float) -> bool:
    """The force criterion of a propelled or layered case: the drag varies by less than ``tolerance`` over the
    last ``window`` iterations and every initial residual is below FORCE_RESIDUAL_CAP (a disk's
    momentum source leaves the U residual on a plateau of a few 1e-4)."""
    if force_variation(case, window) >= tolerance:
        return False
    try:
        res = _last_residuals(Path(case))
        res.pop("Time")
        return max(res.values()) < FORCE_RESIDUAL_CAP
    except (OpenFOAMError, OSError, ValueError):
        return False


@dataclass(frozen=True)
class SolveReport:
    """How a simpleFoam run ended: iterations, the last initial residual of each field, the
    residual target, the force coefficients on the hull at the last iteration, and how much the
    drag varied over the force window."""

    iterations: int
    residuals: dict[str, float]
    target: float
    cd: float
    cl: float
    force_variation: float = float("inf")
    force_tolerance: float = 0.0

    @property
    def how(self) -> str | None:
        """``residuals`` (every initial residual below the target), ``forces`` (the force
        criterion), or None (not converged)."""
        if all(r < self.target for r in self.residuals.values()):
            return "residuals"
        if self.force_variation < self.force_tolerance and max(self.residuals.values()) < FORCE_RESIDUAL_CAP:
            return "forces"
        return None

    @property
    def converged(self) -> bool:
        return self.how is not None


def read_table(path: Path) -> tuple[list[str], list[list[str]]]:
    """A function object's ``.dat`` table: the column names of its last ``#`` header line, rows."""
    names, rows = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            cols = line[1:].split()
            if cols and cols[0] == "Time":
                names = cols
        elif line.strip():
            rows.append(line.split())
    if not names or not rows:
        raise OpenFOAMError(f"{path}: no header or no rows")
    return names, rows


def _last_residuals(case: Path) -> dict[str, float]:
    names, rows = read_table(_single(case / "postProcessing" / "solverInfo", "solverInfo.dat"))
    last = dict(zip(names, rows[-1]))
    res = {"Time": float(last["Time"])}
    for f in ("U", "p", "k", "omega", "epsilon"):
        vals = [
            float(last[c]) for c in (f"{f}x_initial", f"{f}y_initial", f"{f}z_initial", f"{f}_initial") if c in last
        ]
        if vals:
            res[f] = max(vals)
    for f in ("U", "p", "k"):
        if f not in res:
            raise OpenFOAMError(f"{case}: solverInfo has no initial residual of {f}")
    return res


def solve_report(case: Path, target: float, force_window: int = 100, force_tolerance: float = 0.0) -> SolveReport:
    case = Path(case)
    res = _last_residuals(case)
    iterations = int(res.pop("Time"))
    fnames, frows = read_table(_single(case / "postProcessing" / "forceCoeffs", "coefficient.dat"))
    flast = dict(zip(fnames, frows[-1]))
    return SolveReport(
        iterations=iterations,
        residuals=res,
        target=target,
        cd=float(flast["Cd"]),
        cl=float(flast["Cl"]),
        force_variation=force_variation(case, force_window),
        force_tolerance=force_tolerance,
    )


def _single(folder: Path, name: str) -> Path:
    """The newest ``name`` under ``folder/<start time>/`` (a restart writes another start folder)."""
    hits = sorted(folder.glob(f"*/{name}"), key=lambda p: float(p.parent.name))
    if not hits:
        raise OpenFOAMError(f"{folder}: no {name} (did the solver start?)")
    return hits[-1]


def latest_time(case: Path) -> Path:
    """The newest time folder other than 0 (the solution)."""
    times = [p for p in Path(case).iterdir() if p.is_dir() and _is_number(p.name) and float(p.name) > 0]
    if not times:
        raise OpenFOAMError(f"{case}: no solution time folder was written")
    return max(times, key=lambda p: float(p.name))


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def read_cells(case: Path):
    """The solved cells of ``case`` as a :class:`~.sampling.CellField`: runs postProcess for the
    cell centres, volumes and the limited velocity gradient of the last time, then reads them."""
    case = Path(case)
    run_step(case, "postProcess", "-latestTime", "-funcs", "(writeCellCentres writeCellVolumes grad(U))")
    return load_cells(latest_time(case))


def load_cells(time_dir: Path):
    """A time folder's ``C``, ``V``, ``U`` and ``grad(U)`` (ASCII or binary) read with foamlib."""
    from foamlib import FoamFieldFile

    from .sampling import CellField

    time_dir = Path(time_dir)

    def field(name: str, width: int, n: int | None = None) -> np.ndarray:
        path = time_dir / name
        if not path.exists():
            raise OpenFOAMError(f"{time_dir}: {name} was not written")
        values = np.asarray(FoamFieldFile(path).internal_field, dtype=np.float64)
        if values.shape == (width,) and n is not None and width > 1 or values.ndim == 0:
            return np.broadcast_to(values.reshape(1, width), (n, width)).copy()  # uniform: every cell alike
        if values.size % width or (n is not None and values.size != n * width):
            raise OpenFOAMError(
                f"{path}: expected {width} values for each of {n or 'the'} cells, got shape {values.shape}"
            )
        return values.reshape(-1, width)

    u = field("U", 3)
    n = len(u)
    return CellField(
        centres=field("C", 3, n),
        volumes=field("V", 1, n).reshape(-1),
        velocity=u,
        gradient=field("grad(U)", 9, n).reshape(-1, 3, 3),
    )
