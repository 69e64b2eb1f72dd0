"""Fields and paths for ParaView (and any VTK reader), written with VTK itself.

Fields go to VTK image data (``.vti``): one cell per voxel, so the grid has R + 1 points per
axis, spacing = voxel edge (m) and origin = the grid's corner (m) in the hull frame; cell arrays
``truth`` (m/s), ``prediction`` and ``difference`` (prediction - truth, m/s) when a prediction
is given, and ``hull`` (1 on solid voxels). Paths go to VTK poly data (``.vtp``): one polyline
per path through voxel centres (m), point arrays ``velocity`` (true speed, m/s) and
``cumulative_energy`` (J, the planner's edge costs summed from the start), cell arrays
``planner`` (index into the field data ``planner_names``) and ``start``.

VTK is an optional extra (``pip install -e '.[vtk]'``); without it these functions raise an
ImportError that says so. Files are written to a temporary name and renamed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..atomic import atomic_path


def _vtk():
    try:
        import vtk  # noqa: F401
        from vtkmodules.util import numpy_support
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise ImportError(f"VTK export needs the vtk package: pip install -e '.[vtk]' ({exc})") from exc
    import vtk

    return vtk, numpy_support


def _write(writer, data, path: Path) -> Path:
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            writer.SetFileName(str(tmp))
            writer.SetInputData(data)
            writer.SetDataModeToAppended()
            writer.EncodeAppendedDataOff()
            writer.SetCompressorTypeToZLib()
            if writer.Write() != 1:
                raise OSError(f"{path}: VTK writer failed (disk full or folder not writable?)")
    except PermissionError as err:
        raise PermissionError(f"{path}: cannot write here ({err.strerror})") from None
    return path


def write_field_vti(
    path: str | Path,
    truth: np.ndarray,
    solid: np.ndarray,
    voxel_m: float,
    origin_m: Sequence[float],
    prediction: np.ndarray | None = None,
) -> Path:
    """truth, prediction: (R0, R1, R2) m/s; solid: same shape, bool. Returns the path written."""
    vtk, ns = _vtk()
    truth = np.asarray(truth, np.float32)
    if np.shape(solid) != truth.shape or (prediction is not None and np.shape(prediction) != truth.shape):
        raise ValueError(f"{path}: truth {truth.shape}, solid {np.shape(solid)} and prediction must have one shape")
    img = vtk.vtkImageData()
    img.SetDimensions(*(n + 1 for n in truth.shape))
    img.SetSpacing(float(voxel_m), float(voxel_m), float(voxel_m))
    img.SetOrigin(*(float(o) for o in origin_m))
    arrays = {"truth": truth, "hull": np.asarray(solid, np.uint8)}
    if prediction is not None:
        pred = np.asarray(prediction, np.float32)
        arrays["prediction"] = pred
        arrays["difference"] = pred - truth
    for name, a in arrays.items():
        # VTK runs x fastest: Fortran order of an (x, y, z) array
        va = ns.numpy_to_vtk(np.ascontiguousarray(a.ravel(order="F")), deep=True)
        va.SetName(name)
        img.GetCellData().AddArray(va)
    img.GetCellData().SetActiveScalars("truth")
    return _write(vtk.vtkXMLImageDataWriter(), img, Path(path))


def write_paths_vtp(
    path: str | Path,
    paths: Mapping[str, Sequence[np.ndarray]],
    truth: np.ndarray,
    voxel_m: float,
    origin_m: Sequence[float],
) -> Path:
    """paths: {planner: [(L, 3) voxel indices, ...]}; ``truth`` (R, R, R) m/s supplies each
    point's velocity and the cumulative energy (drag x step length, the planner's cost)."""
    from planning import DragModel

    vtk, ns = _vtk()
    drag = DragModel()
    truth = np.asarray(truth, np.float64)
    pts, vel, energy, planner_ids, start_ids = [], [], [], [], []
    lines = vtk.vtkCellArray()
    names = list(paths)
    offset = 0
    for pi, name in enumerate(names):
        for si, p in enumerate(paths[name]):
            p = np.asarray(p, np.int64)
            q = np.clip(p, 0, np.asarray(truth.shape) - 1)
            v = truth[q[:, 0], q[:, 1], q[:, 2]]
            steps = np.sqrt((np.diff(p, axis=0) ** 2).sum(1)) * voxel_m
            e = np.concatenate([[0.0], np.cumsum(drag.force(v[1:]) * steps)])
            pts.append(np.asarray(origin_m, float) + (p + 0.5) * voxel_m)
            vel.append(v)
            energy.append(e)
            line = vtk.vtkPolyLine()
            line.GetPointIds().SetNumberOfIds(len(p))
            for k in range(len(p)):
                line.GetPointIds().SetId(k, offset + k)
            lines.InsertNextCell(line)
            offset += len(p)
            planner_ids.append(pi)
            start_ids.append(si)
    poly = vtk.vtkPolyData()
    points = vtk.vtkPoints()
    points.SetData(ns.numpy_to_vtk(np.concatenate(pts) if pts else np.zeros((0, 3)), deep=True))
    poly.SetPoints(points)
    poly.SetLines(lines)
    for name, a in (("velocity", vel), ("cumulative_energy", energy)):
        va = ns.numpy_to_vtk(np.concatenate(a) if a else np.zeros(0), deep=True)
        va.SetName(name)
        poly.GetPointData().AddArray(va)
    for name, a in (("planner", planner_ids), ("start", start_ids)):
        va = ns.numpy_to_vtk(np.asarray(a, np.int32), deep=True)
        va.SetName(name)
        poly.GetCellData().AddArray(va)
    labels = vtk.vtkStringArray()
    labels.SetName("planner_names")
    for n in names:
        labels.InsertNextValue(n)
    poly.GetFieldData().AddArray(labels)
    return _write(vtk.vtkXMLPolyDataWriter(), poly, Path(path))


def export_condition(dataset: str | Path, index: int, out: str | Path, prediction: np.ndarray | None = None) -> Path:
    """``python -m surrogates.data vtk``: one condition's truth and hull as ``.vti``; given
    ``prediction`` ((R, R, R) m/s, e.g. from ``python -m surrogates.inference vtk``), its
    prediction and difference too."""
    from .dataset import load_dataset

    ds = load_dataset(dataset)
    try:
        if not 0 <= int(index) < ds.n_conditions:
            raise ValueError(f"{dataset}: --index {index}: expected 0 to {ds.n_conditions - 1}")
        return write_field_vti(out, ds.velocity[int(index)], ds.solid, ds.voxel_m, ds.origin_m, prediction)
    finally:
        ds.close()
