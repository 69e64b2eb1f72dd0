"""A pipeline's prediction of one dataset condition as ParaView image data (``.vti``): the
truth, hull, prediction and difference cell arrays of ``surrogates.data.paraview``."""

from __future__ import annotations

from pathlib import Path

from ..data.dataset import load_dataset
from ..data.paraview import export_condition
from ..symmetry import check_symmetry
from .settings import InferenceSettings


def export_prediction(
    dataset: str | Path,
    index: int,
    out: str | Path,
    slice_ckpt: str,
    volume_ckpt: str,
    settings: InferenceSettings = InferenceSettings(),
) -> Path:
    """``python -m surrogates.inference vtk``: condition ``index`` of ``dataset`` with the
    pipeline's prediction ((R, R, R) m/s) and its difference, run with ``settings`` as an
    evaluation row runs (its mirror planes checked on the solid mask and this condition's field)."""
    ds = load_dataset(dataset)
    try:
        if not 0 <= int(index) < ds.n_conditions:
            raise ValueError(f"{dataset}: --index {index}: expected 0 to {ds.n_conditions - 1}")
        check_symmetry(ds.solid, ds.velocity, ds.speed, ds.angle, [int(index)], settings.symmetry, str(dataset))
        pipe = settings.pipeline(slice_ckpt, volume_ckpt)
        speed, angle, resolution = float(ds.speed[index]), float(ds.angle[index]), ds.resolution
    finally:
        ds.close()
    return export_condition(dataset, index, out, pipe.predict(speed, angle, resolution).velocity)
