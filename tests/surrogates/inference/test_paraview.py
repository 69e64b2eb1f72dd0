"""The pipeline's prediction as ParaView image data, with the evaluation's inference settings."""

import numpy as np
import pytest

pytest.importorskip("vtk", reason="the vtk extra (pip install -e '.[vtk]'; make test installs it)")

from tests.vtk_read import cell_array, read_vti  # noqa: E402

from surrogates.data import load_dataset  # noqa: E402
from surrogates.inference.__main__ import main as inference_cli  # noqa: E402


def test_the_exported_prediction_takes_the_evaluation_settings(small_dataset, tiny_checkpoints, tmp_path):
    ds = load_dataset(small_dataset)
    i = int(np.flatnonzero(ds.angle == 0)[0])
    R = ds.resolution
    ck = ["--slice-ckpt", str(tiny_checkpoints["slice2d"]), "--ckpt", str(tiny_checkpoints["patchgan"])]
    plain, mirrored = tmp_path / "plain.vti", tmp_path / "mirrored.vti"
    assert inference_cli(["vtk", str(small_dataset), "--index", str(i), "--out", str(plain), *ck]) == 0
    assert (
        inference_cli(
            [
                "vtk",
                str(small_dataset),
                "--index",
                str(i),
                "--out",
                str(mirrored),
                *ck,
                "--impose-slices",
                "--symmetry",
                "y,z",
            ]
        )
        == 0
    )
    a, b = (cell_array(read_vti(p), "prediction", (R, R, R)) for p in (plain, mirrored))
    assert (
        np.allclose(b, b[:, ::-1, :], atol=1e-6)
        and np.allclose(b, b[:, :, ::-1], atol=1e-6)
        and not np.allclose(a, a[:, ::-1, :], atol=1e-6)
    )
    assert (
        inference_cli(["vtk", str(small_dataset), "--index", str(i), "--out", str(mirrored), *ck, "--symmetry", "x"])
        == 2
    )  # named error
    img = read_vti(tmp_path / "plain.vti")
    truth = cell_array(img, "truth", (R, R, R))
    assert np.allclose(cell_array(img, "difference", (R, R, R)), a - truth, atol=1e-5)
