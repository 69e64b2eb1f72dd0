"""The time-averaged answer of an unsteady condition, on fixture case folders: which runs are
averaged, the controlDict of the continued run, the mean of the drag and its halves, UMean as U."""

import numpy as np
import pytest

from surrogates.data.rans.averaging import (
    AVERAGE_ITERATIONS,
    MEAN_TOLERANCE,
    WRITE_EVERY,
    averageable,
    continue_with_average,
    wants_average,
    mean_forces,
    use_mean_velocity,
)
from surrogates.data.rans.case import CaseSettings, write_flow_case
from surrogates.data.rans.solver import OpenFOAMError


def test_only_a_run_that_reached_the_cap_with_small_residuals_and_a_bounded_drag_is_averaged():
    res = {"U": 5e-4, "p": 1e-5, "k": 1e-5}
    assert averageable(1000, 1000, res, 0.03)  # the 0.5 m/s, 45 deg shedding case
    assert not averageable(640, 1000, res, 0.03)  # stopped early: a fault, not shedding
    assert not averageable(1000, 1000, {**res, "p": 0.3}, 0.03)  # diverging
    assert not averageable(1000, 1000, res, 0.5)  # the drag swings by half: no mean stands for it


@pytest.fixture
def case(tmp_path):
    c = tmp_path / "U0.500_A45.000"
    mesh = tmp_path / "mesh"
    (mesh / "constant" / "polyMesh").mkdir(parents=True)
    write_flow_case(c, mesh, 0.5, 45.0, CaseSettings())
    return c


def test_the_continued_run_starts_from_the_cap_and_averages_u_from_it(case):
    ctrl = case / "system" / "controlDict"
    ctrl.write_text(ctrl.read_text().replace("stopAt          endTime;", "stopAt          writeNow;"))
    end = continue_with_average(case, 1000)
    text = ctrl.read_text()
    assert end == 1000 + AVERAGE_ITERATIONS and end % WRITE_EVERY == 0
    assert "startFrom       latestTime;" in text and "stopAt          endTime;" in text
    assert f"endTime         {end};" in text and f"writeInterval   {WRITE_EVERY};" in text
    assert "type            fieldAverage;" in text and "timeStart       1000;" in text
    assert "U { mean on; prime2Mean off; base time; }" in text
    # a run whose residuals already meet the target would stop at once: no residual control
    sol = (case / "system" / "fvSolution").read_text()
    assert "residualControl {}" in sol and "p 0.0001" not in sol.split("residualControl")[1].split("}")[0]
    # the functions block still closes: fieldAverage sits inside it, beside forceCoeffs
    body = text[text.index("functions") :]
    assert body.count("{") == body.count("}") and body.index("forceCoeffs") < body.index("fieldAverage")
    # a run stopped by the force monitor at any iteration ends on a written multiple
    assert continue_with_average(case, 437) == 1000 and text.count("fieldAverage") == ctrl.read_text().count(
        "fieldAverage"
    )


def _forces(case, start, cd):
    d = case / "postProcessing" / "forceCoeffs" / str(start)
    d.mkdir(parents=True)
    rows = "\n".join(f"{start + i + 1}\t0\t{c:.8e}\t{0.1 * c:.8e}\t0\t0" for i, c in enumerate(cd))
    (d / "coefficient.dat").write_text("# Force coefficients\n# Time\tCm\tCd\tCl\tCl(f)\tCl(r)\n" + rows + "\n")
    # the first run's rows, which the mean must not read
    first = case / "postProcessing" / "forceCoeffs" / "0"
    first.mkdir(parents=True, exist_ok=True)
    (first / "coefficient.dat").write_text("# Time\tCm\tCd\tCl\tCl(f)\tCl(r)\n1\t0\t9.0\t9.0\t0\t0\n")


def test_the_mean_drag_of_a_shedding_run_settles_and_a_drifting_one_does_not(case):
    i = np.arange(500)
    _forces(case, 1000, 0.30 * (1 + 0.03 * np.sin(2 * np.pi * i / 50)))  # +-3 %, 10 periods
    m = mean_forces(case, 1000)
    assert m.iterations == 500 and m.cd == pytest.approx(0.30, rel=1e-4) and m.cl == pytest.approx(0.03, rel=1e-3)
    assert m.variation < 1e-3 and m.settled()

    drift = case.parent / "drift"
    drift.mkdir()
    _forces(drift, 1000, 0.30 * (1 + 0.04 * i / 500))  # a 4 % drift: halves 2 % apart
    m = mean_forces(drift, 1000)
    assert m.variation == pytest.approx(0.02, rel=0.02) and not m.settled(MEAN_TOLERANCE)


def test_a_window_with_too_few_rows_is_an_error_naming_the_case(case):
    _forces(case, 1000, [0.3] * 5)
    with pytest.raises(OpenFOAMError, match="5 force rows after iteration 1000"):
        mean_forces(case, 1000)


def test_umean_becomes_u_and_the_last_iterate_is_kept(tmp_path):
    t = tmp_path / "1500"
    t.mkdir()
    head = b"FoamFile\n{\n    version 2.0;\n    format binary;\n    class volVectorField;\n    object      %s;\n}\n"
    (t / "U").write_bytes(head % b"U" + b"instant")
    (t / "UMean").write_bytes(head % b"UMean" + b"mean\x00\x01")
    use_mean_velocity(t)
    assert (t / "U").read_bytes() == head % b"U" + b"mean\x00\x01"
    assert (t / "U.last").read_bytes().endswith(b"instant")
    with pytest.raises(OpenFOAMError, match="UMean was not written"):
        use_mean_velocity(tmp_path)


def test_a_closed_hull_is_averaged_only_when_it_sheds_and_an_open_bay_whenever_it_did_not_fail():
    # (bay_open, converged, forces settled within 1 %, shedding at the cap)
    assert not wants_average(False, True, True, False)  # a steady condition: its answer stands
    assert wants_average(False, False, False, True)  # the 0.5 m/s, 45 deg case
    assert not wants_average(False, False, False, False)  # a failure stays one
    assert wants_average(True, True, False, False)  # the open bay at 30 deg: residuals met, drag moving 2 %
    assert wants_average(True, False, True, False) and wants_average(True, False, False, True)
    assert not wants_average(True, False, False, False)
