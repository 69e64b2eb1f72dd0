"""The RANS dataset file from solved case folders: what is left out and listed, resume, the
data card, and --collect (write what is solved, solve nothing). No OpenFOAM needed."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from surrogates.data.geometry import Grid, voxelise_hull
from surrogates.data.rans import build, case, conditions, records
from surrogates.data.rans.dataset import write_rans_dataset


SOLVER = "OpenFOAM v1912-patch1 simpleFoam kOmegaSST"


def _fake_done(
    root: Path, speed: float, angle: float, R: int, converged=True, failure=None, settings=case.CaseSettings()
):
    c = root / conditions.condition_name(speed, angle)
    c.mkdir(parents=True)
    grid = Grid(R)
    solid = voxelise_hull(grid)
    v = np.where(solid, 0.0, speed * (1 + 0.01 * np.sin(grid.points()[..., 0] / 10))).astype(np.float32)
    if converged:
        np.savez_compressed(c / "voxels.npz", **{f"speed_{R}": v, f"vector_{R}": np.stack([v, 0 * v, 0 * v])})
    prov = {
        "speed": speed,
        "angle": angle,
        "converged": converged,
        "cells": 10,
        "iterations": 100,
        "residuals": {"U": 9e-5, "p": 1e-6, "k": 2e-5, "omega": 1e-6},
        "solver": SOLVER,
        "wall_s": 1.0,
        "filled_voxels": {str(R): 0},
        "finished": True,
        "identity": records.case_identity(settings, SOLVER, speed=speed),
    }
    if failure:
        prov["failure"] = failure
    (c / "provenance.json").write_text(json.dumps(prov))


def test_dataset_leaves_out_and_lists_unconverged_conditions(tmp_path):
    from surrogates.data.dataset import load_dataset

    settings = case.CaseSettings()
    root = tmp_path / "cases" / settings.mesh
    _fake_done(root, 1.0, 0.0, 32)
    _fake_done(root, 2.0, 0.0, 32, converged=False, failure="not converged in 1000 iterations")
    pairs = [(1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]
    path, left_out = write_rans_dataset(tmp_path / "r.h5", tmp_path / "cases", pairs, settings, 32)
    assert len(left_out) == 2
    assert "not converged in 1000" in left_out[0] and "not solved yet" in left_out[1]
    with load_dataset(path) as ds:
        assert ds.n_conditions == 1 and ds.source == "openfoam-v1912-simpleFoam-kOmegaSST-layers"
        assert ds.has_vectors
        assert ds.metadata["left_out"] == left_out
        assert ds.metadata["conditions"][0]["iterations"] == 100
    with pytest.raises(ValueError, match="no field at 64"):
        write_rans_dataset(tmp_path / "r64.h5", tmp_path / "cases", pairs, settings, 64)
    # the same cases asked for with another residual target: left out, naming the field
    other = case.CaseSettings(residual=1e-5)
    with pytest.raises(ValueError, match=r"residual_target: got 0.0001, expected 1e-05"):
        write_rans_dataset(tmp_path / "r5.h5", tmp_path / "cases", pairs, other, 32)
    with pytest.raises(ValueError, match="no converged condition"):
        write_rans_dataset(tmp_path / "r2.h5", tmp_path / "cases", [(2.0, 0.0)], settings, 32)
    assert not (tmp_path / "r2.h5").exists()


def test_resume_skips_done_conditions_and_redoes_killed_ones(tmp_path):
    root = tmp_path / "medium"
    _fake_done(root, 1.0, 0.0, 32)
    _fake_done(root, 2.0, 0.0, 32, converged=False, failure="diverged")
    (root / conditions.condition_name(3.0, 0.0)).mkdir()  # killed mid-solve: no provenance
    assert not build._needs_solving(root / conditions.condition_name(1.0, 0.0), retry_failed=False)
    assert not build._needs_solving(root / conditions.condition_name(2.0, 0.0), retry_failed=False)
    assert build._needs_solving(root / conditions.condition_name(2.0, 0.0), retry_failed=True)
    assert build._needs_solving(root / conditions.condition_name(3.0, 0.0), retry_failed=False)
    os.remove(root / conditions.condition_name(1.0, 0.0) / "voxels.npz")  # a converged case whose fields were lost
    assert build._needs_solving(root / conditions.condition_name(1.0, 0.0), retry_failed=False)


def test_the_data_card_states_solver_convergence_and_the_split(tmp_path):
    from surrogates.data.rans.card import data_card

    settings = case.CaseSettings()
    root = tmp_path / "cases" / settings.mesh
    for s in (1.0, 2.0):
        _fake_done(root, s, 0.0, 32)
    # the second one shed: its answer is the mean over 500 iterations after the cap
    rec = root / conditions.condition_name(2.0, 0.0) / "provenance.json"
    prov = json.loads(rec.read_text())
    prov.update(convergence="time-average", averaged_from=1000, averaged_iterations=500, mean_force_variation=0.0031)
    rec.write_text(json.dumps(prov))
    path, _ = write_rans_dataset(
        tmp_path / "r.h5", tmp_path / "cases", [(1.0, 0.0), (2.0, 0.0)], settings, 32, vectors=False
    )
    text = data_card(
        path, "python -m surrogates.data rans ...", {"train": [(1.0, 0.0)], "val": [], "test": [(2.0, 0.0)]}
    )
    assert "openfoam-v1912-simpleFoam-kOmegaSST" in text and "2 conditions" in text
    assert "100-100 iterations" in text and "test (1): (2, 0)" in text
    assert "every condition converged (1 by residuals, 1 time-averaged over 500 iterations" in text
    assert "halves within 0.31 %" in text
    from surrogates.data.dataset import load_dataset

    with load_dataset(path) as ds:
        kept = {c["speed"]: c for c in ds.metadata["conditions"]}
    assert kept[2.0]["averaged_iterations"] == 500 and "averaged_from" not in kept[1.0]
    from surrogates.data.__main__ import main

    split = tmp_path / "split.json"
    split.write_text(json.dumps({"train": [[1.0, 0.0]], "val": [], "test": [[2.0, 0.0]]}))
    note = "GCI of the saving on this mesh: 5.5 % (0 deg)"
    assert (
        main(["card", str(path), "--rebuild", "python -m surrogates.data rans", "--split", str(split), "--note", note])
        == 0
    )
    card = (tmp_path / "DATA_CARD_r.md").read_text()
    assert f"* {note}" in card and "* test (1): (2, 0)" in card and "`python -m surrogates.data rans`" in card


def _collect_args(speeds: str, cases, out) -> list[str]:
    """``python -m surrogates.data rans --collect`` of the bare hull at 0 deg, 32^3."""
    return [
        "rans",
        "--speeds",
        speeds,
        "--angles",
        "0",
        "--cases",
        str(cases),
        "--resolution",
        "32",
        "--sample",
        "32",
        "--out",
        str(out),
        "--collect",
        "--propeller",
        "none",
    ]


def test_collect_writes_what_is_solved_and_solves_nothing(tmp_path, monkeypatch, capsys):
    from surrogates.data.__main__ import main
    from surrogates.data.dataset import load_dataset

    monkeypatch.setenv("PATH", str(tmp_path))  # no OpenFOAM: collecting must not need it
    root = tmp_path / "cases" / "medium"
    _fake_done(root, 1.0, 0.0, 32)
    _fake_done(root, 2.0, 0.0, 32)
    out = tmp_path / "part.h5"
    assert main(_collect_args("1,2,3", tmp_path / "cases", out) + ["--no-vectors"]) == 0
    assert "2 of 3 conditions, 1 left out" in capsys.readouterr().out
    with load_dataset(out) as ds:
        assert sorted(ds.speed.tolist()) == [1.0, 2.0]
        assert ds.metadata["left_out"] == ["U=3 m/s, angle=0 deg: not solved yet"]
    assert main(_collect_args("1", tmp_path / "none", out)) == 2
    assert "no medium case folders to collect" in capsys.readouterr().err
