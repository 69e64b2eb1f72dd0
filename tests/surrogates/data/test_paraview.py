"""Every VTK file we write is read back with VTK's own XML readers."""

import numpy as np
import pytest

vtk = pytest.importorskip("vtk", reason="the vtk extra (pip install -e '.[vtk]'; make test installs it)")
from vtkmodules.util import numpy_support as ns  # noqa: E402

from tests.vtk_read import cell_array, read_vti  # noqa: E402

from planning import plan, sample_starts  # noqa: E402
from surrogates.data import load_dataset  # noqa: E402
from surrogates.data.__main__ import main as data_cli  # noqa: E402
from surrogates.data.paraview import write_field_vti, write_paths_vtp  # noqa: E402


def test_field_vti_round_trip(small_dataset, tmp_path):
    ds = load_dataset(small_dataset)
    out = tmp_path / "c3.vti"
    assert data_cli(["vtk", str(small_dataset), "--index", "3", "--out", str(out)]) == 0
    img = read_vti(out)
    R = ds.resolution
    assert img.GetDimensions() == (R + 1, R + 1, R + 1)
    assert np.allclose(img.GetSpacing(), [ds.voxel_m] * 3)
    assert np.allclose(img.GetOrigin(), ds.origin_m)
    truth = cell_array(img, "truth", (R, R, R))
    assert np.allclose(truth, ds.velocity[3], atol=1e-6)
    assert truth.max() == pytest.approx(float(ds.velocity[3].max()), rel=1e-6)
    assert (cell_array(img, "hull", (R, R, R)).astype(bool) == ds.solid).all()
    pred = ds.velocity[3] * 1.1
    write_field_vti(tmp_path / "p.vti", ds.velocity[3], ds.solid, ds.voxel_m, ds.origin_m, prediction=pred)
    img = read_vti(tmp_path / "p.vti")
    diff = cell_array(img, "difference", (R, R, R))
    assert np.allclose(diff, 0.1 * ds.velocity[3], atol=1e-5)
    assert data_cli(["vtk", str(small_dataset), "--index", "99", "--out", str(out)]) == 2  # named error


def test_paths_vtp_round_trip(small_dataset, tmp_path):
    ds = load_dataset(small_dataset)
    truth = ds.velocity[5]
    starts = sample_starts(ds.solid, 4, seed=0)
    res = plan(truth, ds.solid, ds.goal_index, starts, ds.voxel_m)
    write_paths_vtp(tmp_path / "paths.vtp", {"cfd": res.paths, "copy": res.paths[:2]}, truth, ds.voxel_m, ds.origin_m)
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(tmp_path / "paths.vtp"))
    r.Update()
    poly = r.GetOutput()
    assert poly.GetNumberOfLines() == 6
    n = sum(len(p) for p in res.paths) + len(res.paths[0]) + len(res.paths[1])
    assert poly.GetNumberOfPoints() == n
    pts = ns.vtk_to_numpy(poly.GetPoints().GetData())
    assert np.allclose(pts[0], np.asarray(ds.origin_m) + (res.paths[0][0] + 0.5) * ds.voxel_m)
    e = ns.vtk_to_numpy(poly.GetPointData().GetArray("cumulative_energy"))
    L0 = len(res.paths[0])
    assert e[0] == 0 and e[L0 - 1] == pytest.approx(res.costs[0], rel=1e-9)  # the planner's own cost
    v = ns.vtk_to_numpy(poly.GetPointData().GetArray("velocity"))
    assert v.min() >= 0 and v.max() <= truth.max() + 1e-6
    names = poly.GetFieldData().GetAbstractArray("planner_names")
    assert [names.GetValue(i) for i in range(names.GetNumberOfValues())] == ["cfd", "copy"]


def test_a_prediction_is_the_inference_command_s(small_dataset, tiny_checkpoints, tmp_path, capsys):
    ck = ["--slice-ckpt", str(tiny_checkpoints["slice2d"]), "--ckpt", str(tiny_checkpoints["patchgan"])]
    assert data_cli(["vtk", str(small_dataset), "--index", "0", "--out", str(tmp_path / "c.vti"), *ck]) == 2
    assert "python -m surrogates.inference vtk" in capsys.readouterr().err
    assert not (tmp_path / "c.vti").exists()
