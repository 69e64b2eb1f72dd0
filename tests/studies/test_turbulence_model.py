"""studies.turbulence_model: two solved cases of one condition side by side."""

import json

import numpy as np
import pytest

from studies.turbulence_model import compare
from surrogates.data.geometry import Grid, voxelise_hull


def _case(root, speed, drag, slow):
    case = root / "medium" / "U2.000_A0.000"
    case.mkdir(parents=True)
    prov = {
        "drag_n": drag,
        "thrust_n": drag,
        "thrust_deduction": 0.15,
        "yplus_mean": 80.0,
        "yplus_in_band": 0.99,
        "iterations": 200,
        "converged": True,
    }
    (case / "provenance.json").write_text(json.dumps(prov))
    grid = Grid(128)
    solid = voxelise_hull(grid)
    v = np.full(solid.shape, speed, np.float32)
    v[solid] = 0
    v[70:, 60:68, 60:68] *= slow  # a slower streak behind the hull
    vec = np.zeros((3, *v.shape), np.float32)
    vec[0] = v
    np.savez(case / "voxels.npz", speed_128=v, vector_128=vec)
    return root


def test_rows_hold_each_model_and_the_difference(tmp_path):
    sst = _case(tmp_path / "sst", 2.0, 1000.0, 1.0)
    rke = _case(tmp_path / "rke", 2.0, 1100.0, 0.8)
    rows = compare(sst, rke, 2.0, 0.0)
    assert [r["model"] for r in rows] == ["kOmegaSST", "realizableKE"]
    assert rows[1]["drag_change_pct"] == pytest.approx(10.0)
    assert rows[0]["max_abs_minus_sst"] == 0.0 and rows[1]["max_abs_minus_sst"] == pytest.approx(0.2, rel=1e-3)
    assert 0 < rows[1]["mean_abs_minus_sst"] < rows[1]["max_abs_minus_sst"]
    assert rows[0]["cfd_saving_pct_128"] == pytest.approx(0.0, abs=1e-6)  # a uniform field: nothing to save


def test_a_missing_solve_is_named(tmp_path):
    sst = _case(tmp_path / "sst", 2.0, 1000.0, 1.0)
    with pytest.raises(FileNotFoundError, match="rke/medium/U2.000_A0.000/voxels.npz"):
        compare(sst, tmp_path / "rke", 2.0, 0.0)
