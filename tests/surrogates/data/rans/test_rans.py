"""The OpenFOAM RANS pipeline: reader, sampler, conditions, solver tables and resume (the case
writer: test_case.py).

Everything here but the last test runs without OpenFOAM (fixtures written by OpenFOAM itself are
in tests/fixtures/openfoam_cube); the last runs the real solver and is marked slow."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from surrogates.data.geometry import Grid
from surrogates.data.rans import build, case, conditions, meshing, sampling, solver
from surrogates.data.rans.dataset import write_rans_dataset

FIXTURE = Path(__file__).resolve().parents[3] / "fixtures" / "openfoam_cube"


def test_reader_reads_openfoam_binary_fields():
    cells = solver.load_cells(FIXTURE)
    assert cells.volumes.shape == (12,)
    np.testing.assert_allclose(cells.volumes, 0.5)  # OpenFOAM wrote V as uniform: broadcast
    a = np.array([1.0, 0.2, -0.1])
    b = np.array([[0.1, 0.02, 0.0], [0.0, -0.05, 0.03], [0.01, 0.0, 0.2]])
    np.testing.assert_allclose(cells.velocity, a + cells.centres @ b, atol=1e-10)
    assert {tuple(c) for c in cells.centres} == {
        (x + 0.5, y + 0.5, z + 0.25) for x in range(3) for y in range(2) for z in (0, 0.5)
    }
    # zeroGradient walls bias the boundary cells' gradient; its x-row is still dU/dx of the field
    np.testing.assert_allclose(cells.gradient[:, 0, 0].mean(), 0.1, rtol=0.35)


def test_reader_names_a_missing_field(tmp_path):
    for name in ("C", "V", "U"):
        shutil.copy(FIXTURE / name, tmp_path / name)
    with pytest.raises(solver.OpenFOAMError, match=r"grad\(U\) was not written"):
        solver.load_cells(tmp_path)


def _lattice(n: int, fn, refine=None) -> sampling.CellField:
    """An n^3 cubic lattice over the 155 m cube, cells in ``refine`` split into 8; u = fn(x)."""
    h = 155.0 / n
    c = (np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * h - 77.5
    e = np.full(len(c), h)
    if refine is not None:
        sel = refine(c)
        off = (np.stack(np.meshgrid(*[[-0.25, 0.25]] * 3, indexing="ij"), -1).reshape(-1, 3)) * h
        kids = (c[sel][:, None, :] + off[None]).reshape(-1, 3)
        c = np.concatenate([c[~sel], kids])
        e = np.concatenate([e[~sel], np.full(len(kids), h / 2)])
    u, g = fn(c)
    return sampling.CellField(centres=c, volumes=e**3, velocity=u, gradient=g)


def _linear(c):
    a = np.array([2.0, 0.3, -0.1])
    b = np.array([[1e-3, 2e-3, 0.0], [0.0, -1e-3, 5e-4], [3e-4, 0.0, 2e-3]])
    return a + c @ b, np.broadcast_to(b, (len(c), 3, 3)).copy()


@pytest.mark.parametrize("n,R", [(16, 64), (32, 64), (32, 128), (64, 64)])
def test_sampler_reproduces_a_linear_field_exactly(n, R):
    cells = _lattice(n, _linear, refine=lambda c: np.abs(c).max(1) < 20)
    grid = Grid(R)
    vf = sampling.average_cells(cells, grid, np.zeros((R,) * 3, bool))
    want, _ = _linear(grid.points().reshape(-1, 3))
    np.testing.assert_allclose(vf.vector.reshape(3, -1).T, want, atol=1e-9)
    np.testing.assert_allclose(vf.speed.reshape(-1), np.linalg.norm(want, axis=1), rtol=1e-6)
    np.testing.assert_allclose(vf.fluid_fraction, 1.0, atol=1e-9)


def test_sampler_averages_small_cells_by_volume_and_fills_cell_free_water():
    R = 64
    grid = Grid(R)
    cells = _lattice(
        128, lambda c: (np.tile([1.0, 0.0, 0.0], (len(c), 1)) * (1 + (c[:, :1] > 0)), np.zeros((len(c), 3, 3)))
    )
    keep = np.ones(len(cells.volumes), bool)
    hole = np.flatnonzero(_voxel_of(cells.centres, grid) == _flat(grid, (40, 32, 32)))
    keep[hole] = False  # a water voxel no cell reaches: its neighbours' mean
    half = np.flatnonzero(_voxel_of(cells.centres, grid) == _flat(grid, (10, 10, 10)))
    keep[half[:4]] = False  # half the water of one voxel is hull material: the rest is averaged
    cells = sampling.CellField(cells.centres[keep], cells.volumes[keep], cells.velocity[keep], cells.gradient[keep])
    solid = np.zeros((R,) * 3, bool)
    solid[0, 0, 0] = True
    vf = sampling.average_cells(cells, grid, solid)
    assert vf.filled == 1
    assert vf.speed[40, 32, 32] == pytest.approx(2.0)
    assert vf.fluid_fraction[10, 10, 10] == pytest.approx(0.5)
    assert vf.speed[10, 10, 10] == pytest.approx(1.0)
    assert vf.speed[0, 0, 0] == 0.0  # solid voxels hold zero
    # x = 0 is a voxel face: the voxels either side hold 1 and 2 m/s, no mixing
    assert vf.speed[31, 5, 5] == pytest.approx(1.0) and vf.speed[32, 5, 5] == pytest.approx(2.0)


def _voxel_of(points, grid):
    return sampling._voxel_index(points, grid)


def _flat(grid, ijk):
    R = grid.resolution
    return (ijk[0] * R + ijk[1]) * R + ijk[2]


def test_cell_field_refuses_bad_arrays():
    with pytest.raises(ValueError, match="non-finite"):
        sampling.CellField(np.zeros((1, 3)), np.ones(1), np.full((1, 3), np.nan), np.zeros((1, 3, 3)))
    with pytest.raises(ValueError, match="volumes"):
        sampling.CellField(np.zeros((1, 3)), np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3, 3)))


def test_conditions_are_sharded_into_disjoint_blocks_that_cover_the_set():
    full = conditions.plan_conditions("0.5:5.0:0.5", "0:50:5")
    assert len(full) == 110
    shards = [conditions.plan_conditions("0.5:5.0:0.5", "0:50:5", f"{i}/3") for i in range(3)]
    assert sum(shards, []) == full
    for bad in ("3/3", "a/b", "1", "-1/2"):
        with pytest.raises(ValueError, match="--shard"):
            conditions.plan_conditions("1", "0", bad)


def test_schedule_meshes_each_heading_in_the_first_round_and_spans_speeds_early():
    pairs = conditions.plan_conditions("0.5:5.0:0.5", "0:50:5")
    order = conditions.schedule(pairs)
    assert sorted(order) == sorted(pairs)
    assert len({a for _, a in order[:11]}) == 11
    first_speeds = {s for s, _ in order[:33]}
    assert min(first_speeds) == 0.5 and max(first_speeds) == 5.0


def test_missing_solver_is_one_line(monkeypatch, tmp_path, capsys):
    from surrogates.data.__main__ import main

    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(solver.OpenFOAMError, match="OpenFOAM not found.*make openfoam"):
        solver.require_openfoam()
    assert (
        main(
            [
                "rans",
                "--speeds",
                "2",
                "--angles",
                "0",
                "--cases",
                str(tmp_path / "c"),
                "--out",
                str(tmp_path / "x.h5"),
                "--propeller",
                "none",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "OpenFOAM not found" in err[0]
    assert not (tmp_path / "x.h5").exists()


def test_solver_tables_are_read_by_column_name(tmp_path):
    info = tmp_path / "postProcessing" / "solverInfo" / "0"
    info.mkdir(parents=True)
    cols = (
        "Time U_solver Ux_initial Ux_final Ux_iters Uy_initial Uy_final Uy_iters "
        "Uz_initial Uz_final Uz_iters U_converged "
        "p_solver p_initial p_final p_iters p_converged k_solver k_initial k_final k_iters k_converged "
        "omega_solver omega_initial omega_final omega_iters omega_converged"
    )
    row = "120 s 5e-5 1e-6 3 9e-5 1e-6 3 2e-4 1e-6 3 false G 1e-6 1e-8 2 true s 2e-5 1e-7 2 true s 1e-6 1e-8 2 true"
    (info / "solverInfo.dat").write_text(f"# Solver information\n# {cols}\n{row}\n")
    fc = tmp_path / "postProcessing" / "forceCoeffs" / "0"
    fc.mkdir(parents=True)
    (fc / "coefficient.dat").write_text("# Time Cm Cd Cl Cl(f) Cl(r)\n120 0.01 0.17 -0.002 0 0\n")
    rep = solver.solve_report(tmp_path, 1e-4)
    assert rep.iterations == 120 and rep.residuals["U"] == pytest.approx(2e-4)
    assert not rep.converged  # Uz is above the target
    assert rep.cd == pytest.approx(0.17)


needs_openfoam = pytest.mark.skipif(
    shutil.which("simpleFoam") is None, reason="OpenFOAM is not installed (make openfoam installs it)"
)


@pytest.mark.slow
@needs_openfoam
def test_real_case_meshes_solves_flags_and_resumes(tmp_path):
    """A coarse-mesh condition that converges, and one capped at 15 iterations that does not
    (the bare hull without layers: the pipeline's flags and resume, in minutes; the layered,
    propelled case has its own test below)."""
    settings = case.CaseSettings(mesh="coarse", layers=False)
    cases = tmp_path / "cases"
    provs = build.run_conditions(
        cases, [(2.0, 10.0)], settings, workers=1, progress=False, resolutions=(32, 64)
    ).records
    p = provs[(2.0, 10.0)]
    assert p["converged"], p
    assert p["cells"] > 20000 and p["iterations"] < 1000
    assert 0.1 < p["cd"] < 1.0  # along the inflow: 0.17 at 0 deg and 0.87 at 30 deg on the medium mesh
    again = build.run_conditions(
        cases, [(2.0, 10.0)], settings, workers=1, progress=False, resolutions=(32, 64)
    ).records
    assert again[(2.0, 10.0)] == p  # resumed: not solved again
    capped = case.CaseSettings(mesh="coarse", max_iterations=15, layers=False)
    bad = build.run_conditions(cases, [(3.0, 10.0)], capped, workers=1, progress=False, resolutions=(32, 64)).records[
        (3.0, 10.0)
    ]
    assert not bad["converged"] and "not converged in 15 iterations" in bad["failure"]
    # another iteration cap is another case: no restart from the 2 m/s solution of the default cap
    assert bad["restart_from_speed"] is None
    path, left = write_rans_dataset(tmp_path / "r.h5", cases, [(2.0, 10.0), (3.0, 10.0)], settings, 64)
    assert len(left) == 1 and "U=3" in left[0]
    from surrogates.data.dataset import load_dataset

    with load_dataset(path) as ds:
        v = ds.velocity[0][~ds.solid] / 2.0
        assert 0.85 < v.min() < 1.0 and 1.0 < v.max() < 1.4 and abs(v.mean() - 1.0) < 0.01


@pytest.mark.slow
@needs_openfoam
def test_real_propelled_layered_condition_keeps_the_case_promises(tmp_path):
    """The dataset's case (medium mesh, prism layers, the calibrated disk with swirl) at a
    condition the calibration never solved: it converges with thrust = its 0-deg drag within 2 %,
    a single-screw thrust deduction and the hull's y+ in the wall-function band."""
    from surrogates.data.rans.propulsion import calibrated_propeller

    settings = case.CaseSettings(mesh="medium", propeller=calibrated_propeller())
    res = build.run_conditions(tmp_path / "cases", [(2.5, 0.0)], settings, workers=1, progress=False, resolutions=(64,))
    p = res.records[(2.5, 0.0)]
    assert p["converged"], p
    assert abs(p["thrust_n"] / p["drag0_n"] - 1) <= 0.02 and 0.05 <= p["thrust_deduction"] <= 0.35, p
    assert 30 <= p["yplus_mean"] <= 300 and p["yplus_in_band"] >= 0.9 and p["swirl"] is True, p
    assert p["layers"]["faces_extruded"] >= 0.95, p


def test_a_mesh_killed_mid_build_is_rebuilt_and_a_finished_one_reused(tmp_path, monkeypatch):
    calls = []

    def fake_step(case, tool, *args, **kw):
        calls.append(tool)
        return 0.0

    monkeypatch.setattr(meshing, "run_step", fake_step)
    monkeypatch.setattr(meshing, "check_mesh", lambda case: {"cells": 123})
    settings = case.CaseSettings(mesh="coarse")
    half = tmp_path / "mesh_A10.000_low"
    (half / "constant").mkdir(parents=True)  # a killed run's folder: no mesh.json
    out = meshing.ensure_mesh(tmp_path, 10.0, settings)
    assert out == half and json.loads((half / "mesh.json").read_text())["cells"] == 123
    assert calls == ["blockMesh", "snappyHexMesh"]
    assert meshing.ensure_mesh(tmp_path, 10.0, settings) == half and len(calls) == 2  # reused
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


@pytest.mark.slow
@needs_openfoam
def test_real_build_stopped_by_sigterm_leaves_no_solver_and_resumes(tmp_path):
    """The real simpleFoam under a build stopped by SIGTERM: no solver survives, nothing is
    recorded for the case, and the rerun solves it (coarse mesh, 32^3)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    repo = Path(__file__).resolve().parents[4]
    cmd = [
        sys.executable,
        "-m",
        "surrogates.data",
        "rans",
        "--speeds",
        "2",
        "--angles",
        "0",
        "--mesh",
        "coarse",
        "--resolution",
        "32",
        "--sample",
        "32",
        "--cases",
        str(tmp_path / "cases"),
        "--out",
        str(tmp_path / "r.h5"),
        "--workers",
        "1",
        "--propeller",
        "none",
    ]
    proc = subprocess.Popen(
        cmd, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    info = tmp_path / "cases" / "coarse" / "U2.000_A0.000" / "postProcessing" / "solverInfo" / "0" / "solverInfo.dat"
    t0 = time.monotonic()
    while not (info.exists() and len(info.read_text().splitlines()) > 6):
        assert time.monotonic() - t0 < 300 and proc.poll() is None, proc.communicate()
        time.sleep(0.5)

    def solvers():
        out = subprocess.run(["pgrep", "-x", "simpleFoam"], capture_output=True, text=True).stdout.split()
        return [
            int(p) for p in out if Path(f"/proc/{p}/cwd").exists() and str(tmp_path) in os.readlink(f"/proc/{p}/cwd")
        ]

    assert solvers()
    os.kill(proc.pid, signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "Traceback" not in err
    time.sleep(1.0)
    assert solvers() == []
    assert not (tmp_path / "cases" / "coarse" / "U2.000_A0.000" / "provenance.json").exists()
    again = subprocess.run(cmd, cwd=repo, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr
    assert "1 of 1 conditions" in again.stdout
