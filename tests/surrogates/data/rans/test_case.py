"""The RANS case writer: the hull surface, the case folders from the template, their settings and
inflow (no OpenFOAM needed)."""

import re
from collections import Counter

import numpy as np
import pytest

from surrogates.data.geometry import HullGeometry
from surrogates.data.rans import case, hull_stl


def test_hull_surface_is_closed_outward_and_holds_the_hull_volume():
    hull = HullGeometry()
    tri = hull_stl.hull_triangles(hull)
    edges = Counter()
    for t in np.round(tri, 9):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            edges[tuple(sorted((tuple(t[a]), tuple(t[b]))))] += 1
    assert set(edges.values()) == {2}  # every edge shared by exactly two triangles: closed
    vol = hull_stl.enclosed_volume(tri)
    assert vol > 0  # outward normals
    assert vol == pytest.approx(hull_stl.hull_volume(hull), rel=3e-3)
    lo, hi = tri.reshape(-1, 3).min(0), tri.reshape(-1, 3).max(0)
    np.testing.assert_allclose(lo, [hull.bow_x, -hull.beam / 2, -hull.depth / 2], atol=2e-3)
    np.testing.assert_allclose(hi, [hull.stern_x, hull.beam / 2, hull.depth / 2], atol=2e-3)


def test_stl_round_trips_as_text(tmp_path):
    tri = hull_stl.hull_triangles(stations=8, around=8)
    text = hull_stl.write_stl(tmp_path / "hull.stl", tri).read_text()
    assert text.startswith("solid hull") and text.rstrip().endswith("endsolid hull")
    assert text.count("facet normal") == len(tri)


@pytest.mark.parametrize("angle", [0.0, 30.0, 50.0])
def test_case_writer_fills_every_placeholder_and_points_the_inflow(tmp_path, angle):
    settings = case.CaseSettings(mesh="medium")
    mesh = case.write_mesh_case(tmp_path / "mesh", angle, settings)
    (mesh / "constant" / "polyMesh").mkdir()
    flow = case.write_flow_case(tmp_path / "flow", mesh, 2.5, angle, settings)
    for f in list(flow.rglob("*")) + list(mesh.rglob("*")):
        if f.is_file() and f.suffix != ".stl":
            assert "@@" not in f.read_text(), f
    d = case.inflow_direction(angle)
    u_text = (flow / "0" / "U").read_text()
    assert f"uniform ({d[0] * 2.5:.6g} {d[1] * 2.5:.6g} 0)" in u_text
    ctrl = (flow / "system" / "controlDict").read_text()
    drag, lift = (
        np.array(re.search(rf"^\s*{k}\s+\(([^)]*)\)", ctrl, re.M).group(1).split(), float)
        for k in ("dragDir", "liftDir")
    )
    assert abs(drag @ lift) < 1e-6  # forceCoeffs would otherwise orthogonalise dragDir silently
    np.testing.assert_allclose(drag, d, atol=1e-6)
    snappy = (mesh / "system" / "snappyHexMeshDict").read_text()
    assert "mode distance" in snappy and "addLayers       true" in snappy
    assert "nSurfaceLayers 6" in snappy and "firstLayerThickness 0.006" in snappy  # the 0.5-1 m/s band
    assert (mesh / "constant" / "triSurface" / "hullEnds.stl").exists()
    block = (mesh / "system" / "blockMeshDict").read_text()
    assert "(-77.5 -77.5 -77.5)" in block and "(32 32 32)" in block
    values = case.mesh_values(angle, case.MESHES["medium"])
    end = np.array([float(v) for v in values["WAKE_END"].split()])
    assert np.isclose(np.abs(end).max(), 77.5)  # the near-wake cylinder reaches the exit face


def test_template_without_a_value_names_the_file_and_key():
    with pytest.raises(KeyError, match="system/x: no value for SPEED"):
        case.render("magUInf @@SPEED@@;", {}, "system/x")


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"mesh": "huge"}, "--mesh"),
        ({"residual": 0}, "--residual"),
        ({"max_iterations": 2.5}, "--max-iterations"),
        ({"procs": 0}, "--procs"),
    ],
)
def test_case_settings_refuse_bad_values(kw, match):
    with pytest.raises(ValueError, match=match):
        case.CaseSettings(**kw)


def test_freestream_turbulence_is_one_percent_and_viscosity_ratio_100():
    fs = case.freestream(2.0)
    assert fs["k"] == pytest.approx(1.5 * (0.02) ** 2)
    assert fs["nut"] / case.NU_WATER == pytest.approx(100.0)
    assert fs["k"] / fs["omega"] == pytest.approx(fs["nut"])


def _edge_counts(tri):
    undirected, directed = Counter(), Counter()
    for t in np.round(tri, 9):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            undirected[tuple(sorted((tuple(t[a]), tuple(t[b]))))] += 1
            directed[(tuple(t[a]), tuple(t[b]))] += 1
    return undirected, directed


def test_the_open_bay_hull_is_closed_outward_and_lacks_the_cavity():
    hull = HullGeometry()
    tri = hull_stl.hull_with_bay_triangles(hull)
    undirected, directed = _edge_counts(tri)
    assert set(undirected.values()) == {2} and set(directed.values()) == {1}  # closed, one orientation
    expected = hull_stl.hull_volume(hull) - hull_stl.bay_cavity_volume(hull)
    assert hull_stl.enclosed_volume(tri) == pytest.approx(expected, rel=3e-3)  # outward, cavity cut out
    lo = tri.reshape(-1, 3).min(0)
    top = -0.5 * hull.depth + hull.bay_depth
    ceiling = tri[np.all(np.isclose(tri[:, :, 2], top), axis=1)]
    assert len(ceiling) and np.allclose(np.abs(ceiling[:, :, 1]).max(), 0.5 * hull.bay_width)
    assert np.isclose(lo[2], -0.5 * hull.depth, atol=2e-3)
    with pytest.raises(ValueError, match="parallel middle body"):
        hull_stl.hull_with_bay_triangles(HullGeometry(bay_centre_from_bow=2.0))


def test_an_open_bay_case_meshes_the_cut_hull_in_its_own_folder_under_its_own_identity(tmp_path):
    from surrogates.data.rans.meshing import mesh_folder
    from surrogates.data.rans.records import mesh_identity

    closed, open_ = case.CaseSettings(), case.CaseSettings(bay_open=True)
    # the closed hull's identity names no bay (every solved case keeps its identity)
    assert "bay_open" not in mesh_identity(closed) and mesh_identity(open_)["bay_open"] is True
    assert mesh_folder(tmp_path, 30.0, open_, 2.0).name == mesh_folder(tmp_path, 30.0, closed, 2.0).name + "_bay"
    stl = {}
    for name, s in (("closed", closed), ("open", open_)):
        c = case.write_mesh_case(tmp_path / name, 0.0, s, speed=2.0)
        stl[name] = (c / "constant" / "triSurface" / "hull.stl").read_text()
    n = {k: v.count("facet normal") for k, v in stl.items()}
    assert n["open"] == len(hull_stl.hull_with_bay_triangles(HullGeometry()))
    assert n["closed"] == len(hull_stl.hull_triangles(HullGeometry())) != n["open"]
