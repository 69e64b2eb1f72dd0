"""The time-averaged answer of a condition whose flow does not settle: the cross-flow wake at large
headings sheds (the drag keeps varying by 0.7-3 % at the iteration cap), and the open bay's
cavity flow recirculates. Such a case is continued for ``iterations`` more with OpenFOAM's
``fieldAverage`` function object, and its mean velocity stands for the condition.

The answer counts as converged in the mean when the mean drag of the averaging window's two
halves agree within ``tolerance``: the average no longer depends on where it was cut.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .case import CaseSettings
from .solver import OpenFOAMError, _single, latest_time, read_table, solve_report

AVERAGE_ITERATIONS = 500  # iterations averaged
WRITE_EVERY = 100  # the continued run writes every this many iterations; its end is a multiple
MEAN_TOLERANCE = 0.01  # the halves' mean drag agree within this share: the paper's 1 % over 100 iterations
# a run this far from settling is not shedding but failing (diverging, oscillating on the mesh):
# no average stands for it
AVERAGEABLE_VARIATION = 0.10
AVERAGEABLE_RESIDUAL = 1e-2

_FIELD_AVERAGE = """
    fieldAverage
    {{
        type            fieldAverage;
        libs            (fieldFunctionObjects);
        writeControl    writeTime;
        timeStart       {start};
        // steady iterations: the mean over iterations (deltaT 1), not over a physical time
        fields
        (
            U {{ mean on; prime2Mean off; base time; }}
        );
    }}
"""


def averageable(iterations: int, cap: int, residuals: dict[str, float], force_variation: float) -> bool:
    """Whether a run that ended unconverged is shedding (ran to the cap with small residuals and a
    drag varying by less than AVERAGEABLE_VARIATION) rather than failing."""
    return (
        iterations >= cap
        and bool(residuals)
        and max(residuals.values()) < AVERAGEABLE_RESIDUAL
        and force_variation < AVERAGEABLE_VARIATION
    )


def wants_average(bay_open: bool, converged: bool, forces_settled: bool, shedding: bool) -> bool:
    """Whether a finished first run is continued with the average: a shedding run that did not
    converge, and an open bay's run however it stopped short of failing (its residuals can meet
    the target while the cavity's recirculation still moves the drag by a few %)."""
    if bay_open:
        return converged or forces_settled or shedding
    return not converged and shedding


def continue_with_average(case: Path, start: int, iterations: int = AVERAGE_ITERATIONS) -> int:
    """Edit ``case/system/controlDict`` to go on from the time ``start`` written by the first run
    for at least ``iterations`` more, averaging U over them (``UMean`` in the last time folder),
    and empty the SIMPLE ``residualControl`` of ``system/fvSolution`` so that every one of them
    runs; returns the last iteration."""
    if iterations < 10:
        raise ValueError(f"averaging: expected at least 10 iterations, got {iterations}")
    ctrl = Path(case) / "system" / "controlDict"
    text = ctrl.read_text()
    # a timeStep write falls on multiples of writeInterval (the index counts on from ``start``):
    # the end is rounded up to one
    end = -(-(int(start) + int(iterations)) // WRITE_EVERY) * WRITE_EVERY
    text = _set(text, "startFrom", "latestTime", ctrl)
    text = _set(text, "stopAt", "endTime", ctrl)
    text = _set(text, "endTime", str(end), ctrl)
    text = _set(text, "writeInterval", str(WRITE_EVERY), ctrl)
    if "fieldAverage" not in text:
        head, brace, tail = text.rpartition("}")
        if not brace:
            raise OpenFOAMError(f"{ctrl}: no functions block to add fieldAverage to")
        text = head + _FIELD_AVERAGE.format(start=start) + brace + tail
    ctrl.write_text(text)
    # the first run's residual target would end the continued run at its first iteration
    sol = Path(case) / "system" / "fvSolution"
    if sol.exists():
        sol.write_text(re.sub(r"residualControl\s*\{[^{}]*\}", "residualControl {}", sol.read_text()))
    return end


def _set(text: str, key: str, value: str, path: Path) -> str:
    new, n = re.subn(rf"^{key}\s+[^;]+;", f"{key:<15} {value};", text, count=1, flags=re.M)
    if not n:
        raise OpenFOAMError(f"{path}: no {key} entry")
    return new


@dataclass(frozen=True)
class MeanForces:
    """The drag coefficient averaged over the averaging window, and over each half of it."""

    iterations: int
    cd: float
    cl: float
    cd_halves: tuple[float, float]

    @property
    def variation(self) -> float:
        """|difference of the halves' means| / |mean| (the mean's dependence on the window)."""
        a, b = self.cd_halves
        return abs(a - b) / abs(self.cd) if self.cd else float("inf")

    def settled(self, tolerance: float = MEAN_TOLERANCE) -> bool:
        return self.variation < tolerance


def mean_forces(case: Path, start: int) -> MeanForces:
    """The force coefficients of ``case`` averaged over the iterations after ``start``."""
    names, rows = read_table(_single(Path(case) / "postProcessing" / "forceCoeffs", "coefficient.dat"))
    t = np.array([float(r[0]) for r in rows])
    keep = t > start
    if keep.sum() < 10:
        raise OpenFOAMError(
            f"{case}: {int(keep.sum())} force rows after iteration {start}; expected the averaging window"
        )
    cd = np.array([float(r[names.index("Cd")]) for r in rows])[keep]
    cl = np.array([float(r[names.index("Cl")]) for r in rows])[keep]
    half = len(cd) // 2
    return MeanForces(
        iterations=int(keep.sum()),
        cd=float(cd.mean()),
        cl=float(cl.mean()),
        cd_halves=(float(cd[:half].mean()), float(cd[half:].mean())),
    )


def use_mean_velocity(time_dir: Path) -> None:
    """Make the averaged ``UMean`` of ``time_dir`` its ``U`` (kept as ``U.last``), so that the
    sampling and the velocity gradient read the mean flow."""
    time_dir = Path(time_dir)
    mean = time_dir / "UMean"
    if not mean.exists():
        raise OpenFOAMError(f"{time_dir}: UMean was not written (fieldAverage did not run)")
    data = mean.read_bytes()
    head = data[:2048]
    renamed = re.sub(rb"(object\s+)UMean;", rb"\1U;", head, count=1)
    if renamed == head:
        raise OpenFOAMError(f"{mean}: no 'object UMean;' in its header")
    (time_dir / "U").replace(time_dir / "U.last")
    (time_dir / "U").write_bytes(renamed + data[2048:])


@dataclass(frozen=True)
class Averaged:
    """A continued run's mean forces, its wall seconds and the provenance it adds."""

    forces: MeanForces
    solve_s: float
    record: dict


def average_run(case: Path, settings: CaseSettings, start: int, run) -> Averaged:
    """Continue an unsettled run from iteration ``start`` with fieldAverage and make the mean
    velocity the case's answer when it settled; ``run()`` runs the solver on ``case`` and returns
    its wall seconds. The first run's log is kept as log.simpleFoam.0."""
    log = case / "log.simpleFoam"
    if log.exists():
        log.replace(case / "log.simpleFoam.0")
    end = continue_with_average(case, start)
    seconds = run()
    forces = mean_forces(case, start)
    rep = solve_report(case, settings.residual, settings.force_window, settings.force_tolerance)
    if forces.settled():
        use_mean_velocity(latest_time(case))
    return Averaged(
        forces=forces,
        solve_s=seconds,
        record={
            "convergence": "time-average",
            "averaged_from": int(start),
            "averaged_iterations": int(end - start),
            "iterations": rep.iterations,
            "residuals": {k: float(f"{v:.4g}") for k, v in rep.residuals.items()},
            "cd": round(forces.cd, 5),
            "cl": round(forces.cl, 5),
            "mean_force_variation": round(forces.variation, 5),
            "force_variation": rep.force_variation,
        },
    )
