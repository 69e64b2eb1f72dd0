"""The slice model's planes imposed on the volume, and the flow's mirror planes averaged in."""

from pathlib import Path

import numpy as np
import pytest
import torch

from surrogates.data.slices import axis_layers, axis_slices, impose_axis_slices
from surrogates.symmetry import TOLERANCE, check_symmetry, mirror_average, symmetry_names


@pytest.mark.parametrize("R", [8, 9])
def test_imposed_planes_hold_exactly_and_only_their_layers_change(R):
    rng = np.random.default_rng(R)
    vol, h, v = rng.random((2, R, R, R)), rng.random((2, R, R)), rng.random((2, R, R))
    layers = sorted(set(axis_layers(R)))
    line = 0.5 * (h[..., :, layers].mean(-1) + v[..., :, layers].mean(-1))  # where the planes meet
    out = impose_axis_slices(vol, h, v)
    oh, ov = axis_slices(out)
    off = [k for k in range(R) if k not in layers]
    np.testing.assert_allclose(oh[..., off], h[..., off], atol=1e-12)
    np.testing.assert_allclose(ov[..., off], v[..., off], atol=1e-12)
    np.testing.assert_allclose(oh[..., :, layers].mean(-1), line, atol=1e-12)
    np.testing.assert_allclose(ov[..., :, layers].mean(-1), line, atol=1e-12)
    touched = np.zeros((R, R, R), bool)
    touched[:, layers, :] = touched[:, :, layers] = True
    assert np.array_equal(out[:, ~touched], vol[:, ~touched]) and not np.array_equal(out, vol)
    # torch gives the same, and neither input is modified
    t = impose_axis_slices(torch.tensor(vol), torch.tensor(h), torch.tensor(v))
    np.testing.assert_allclose(t.numpy(), out, atol=1e-12)
    np.testing.assert_allclose(
        impose_axis_slices(vol, *axis_slices(vol)), vol, atol=1e-12
    )  # its own planes: nothing moves


def test_imposing_planes_refuses_mismatched_shapes():
    with pytest.raises(ValueError, match=r"expected \(\.\.\., R, R, R\) and \(\.\.\., R, R\)"):
        impose_axis_slices(np.zeros((8, 8, 8)), np.zeros((8, 8)), np.zeros((4, 4)))


def test_mirror_average_is_the_projection_onto_symmetric_fields():
    rng = np.random.default_rng(0)
    truth = rng.random((8, 8, 8))
    truth = 0.5 * (truth + truth[:, :, ::-1])  # z-symmetric
    pred = truth + 0.1 * rng.standard_normal(truth.shape)
    sym = mirror_average(pred, 30.0, ["z"])
    assert np.array_equal(sym, sym[:, :, ::-1])
    assert np.mean((sym - truth) ** 2) < 0.6 * np.mean((pred - truth) ** 2)  # unrepeated noise halves
    # y holds at heading 0 only; torch and numpy agree
    assert np.array_equal(mirror_average(pred, 30.0, ["y"]), pred)
    both = mirror_average(pred, 0.0, ["y", "z"])
    assert np.array_equal(both, both[:, ::-1, :]) and np.array_equal(both, both[:, :, ::-1])
    np.testing.assert_allclose(mirror_average(torch.tensor(pred), 0.0, ["z", "y"]).numpy(), both, atol=1e-12)


def test_symmetry_names_are_checked():
    assert symmetry_names(None) == () and symmetry_names(["z", "y", "z"]) == ("y", "z")
    with pytest.raises(ValueError, match="eval.symmetry='z'.*expected a list"):
        symmetry_names("z", "eval.symmetry")
    with pytest.raises(ValueError, match=r"unknown plane\(s\) \['x'\]"):
        symmetry_names(["x"])


def test_check_symmetry_refuses_an_asymmetric_hull_or_field():
    R = 8
    solid = np.zeros((R, R, R), bool)
    solid[2:6, 3:5, 3:5] = True
    speed, angle = np.array([2.0, 2.0]), np.array([0.0, 30.0])
    v = np.full((2, R, R, R), 2.0)
    check_symmetry(solid, v, speed, angle, [0, 1], ["z", "y"], "data.h5")  # symmetric: passes
    lopsided = solid.copy()
    lopsided[2, 3, 5] = True
    with pytest.raises(ValueError, match="data.h5: field 'solid' is not symmetric about the z = 0 plane"):
        check_symmetry(lopsided, v, speed, angle, [0, 1], ["z"], "data.h5")
    skew = v.copy()
    skew[1, 4, 4, 7] += 2.0 * 3 * TOLERANCE  # 3x the tolerance above freestream, at 30 deg
    with pytest.raises(
        ValueError, match=r"field 'velocity' at 2 m/s, 30 deg differs from its z-mirror by 0\.60% of the speed"
    ):
        check_symmetry(solid, skew, speed, angle, [0, 1], ["z"], "data.h5")
    check_symmetry(solid, skew, speed, angle, [0, 1], ["y"], "data.h5")  # y is only read at heading 0
    check_symmetry(solid, skew, speed, angle, [0], ["z"], "data.h5")  # only the listed (training) conditions are read


def test_the_pipeline_imposes_the_slice_models_planes_and_the_mirrors(tiny_checkpoints):
    from surrogates.inference.pipeline import SurrogatePipeline

    s, p = tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"]
    plain = SurrogatePipeline(s, p)
    imposed = SurrogatePipeline(s, p, impose_slices=True)
    both = SurrogatePipeline(s, p, impose_slices=True, symmetry=["z", "y"])
    speed, angle = 2.0, 0.0
    with torch.no_grad():
        planes = (
            plain.slice_net(torch.tensor([speed]), torch.tensor([angle]), torch.zeros(1, plain.slice_net.latent_dim))
            .float()[0]
            .numpy()
            * speed
        )
    a = plain.predict(speed, angle).velocity
    b = imposed.predict(speed, angle).velocity
    c = both.predict(speed, angle).velocity
    R = a.shape[-1]
    layers = sorted(set(axis_layers(R)))
    # equal wherever the clamp at 0 m/s (a barely trained slice model goes negative) left both layers alone
    unclamped = (
        np.minimum(b[:, :, layers[0]], b[:, :, layers[-1]]) > 0,
        np.minimum(b[:, layers[0], :], b[:, layers[-1], :]) > 0,
    )
    for got, want, ok in zip(axis_slices(b), planes, unclamped):
        ok[:, layers] = False
        assert ok.mean() > 0.9
        np.testing.assert_allclose(got[ok], want[ok], atol=1e-5)
    assert np.abs(axis_slices(a)[0] - planes[0]).max() > 1e-3  # the volume model's own planes differ
    assert np.array_equal(c, c[:, ::-1, :]) and np.array_equal(c, c[:, :, ::-1])
    assert not np.array_equal(b, b[:, :, ::-1])
    c30 = both.predict(speed, 20.0).velocity  # at 20 deg only z holds
    assert np.array_equal(c30, c30[:, :, ::-1]) and not np.array_equal(c30, c30[:, ::-1, :])


def test_each_setting_is_its_own_cache_entry(tiny_checkpoints):
    from surrogates.inference.settings import InferenceSettings
    from evaluation.score.sources import CheckpointSource

    s, p = str(tiny_checkpoints["slice2d"]), str(tiny_checkpoints["patchgan"])
    keys = {
        CheckpointSource("m", s, p).fingerprint,
        CheckpointSource("m", s, p, InferenceSettings(impose_slices=True)).fingerprint,
        CheckpointSource("m", s, p, InferenceSettings(impose_slices=True, symmetry=("z",))).fingerprint,
    }
    assert len(keys) == 3
    assert (
        CheckpointSource("m", s, p).fingerprint
        == CheckpointSource("m", s, p, InferenceSettings(impose_slices=False, symmetry=())).fingerprint
    )


def test_evaluate_refuses_a_symmetry_the_training_fields_lack(small_dataset, tiny_checkpoints, tmp_path):
    import shutil

    import h5py

    from evaluation.run import evaluate
    from tests.evaluation.test_evaluation import eval_cfg

    ckpt = [
        f"ckpt=[{tiny_checkpoints['patchgan']}]",
        f"slice_ckpt={tiny_checkpoints['slice2d']}",
        "eval.paper_heuristic=false",
    ]
    lopsided = tmp_path / "lopsided.h5"
    shutil.copy(small_dataset, lopsided)
    with h5py.File(lopsided, "r+") as f:  # a faster stream above the hull than below it, as a free surface would make
        v = f["velocity"][:]
        v[..., 24:] *= 1.05
        f["velocity"][...] = v
    with pytest.raises(
        ValueError,
        match=r"lopsided.h5 \(eval.symmetry\): field 'velocity' at .* differs from its z-mirror "
        r"by [45]\.\d+% of the speed",
    ):
        evaluate(eval_cfg(lopsided, tmp_path / "r", *ckpt, "eval.symmetry=[z]"))
    with pytest.raises(ValueError, match="eval.impose_slices='yes'"):
        evaluate(eval_cfg(small_dataset, tmp_path / "r", *ckpt, "eval.impose_slices=yes"))


def test_the_report_says_which_settings_made_the_fields(small_dataset, tiny_checkpoints, tmp_path):
    from evaluation.run import evaluate
    from tests.evaluation.test_evaluation import eval_cfg

    ckpt = [
        f"ckpt=[{tiny_checkpoints['patchgan']}]",
        f"slice_ckpt={tiny_checkpoints['slice2d']}",
        "eval.paper_heuristic=false",
        "eval.compare_train=false",
    ]
    r = evaluate(eval_cfg(small_dataset, tmp_path / "r", *ckpt, "eval.impose_slices=true", "eval.symmetry=[y]"))
    text = (Path(r["report"]) / "summary.md").read_text()
    assert "each volume's axis planes set to its slice model's (eval.impose_slices)" in text
    (row,) = [x for x in r["rows"] if x["kind"] == "field"]
    assert (
        row["run"]["impose_slices"] is True
        and row["run"]["symmetry"] == ("y",)
        and row["run"]["settings_from"] == "config"
    )
    assert Path(row["run"]["slice_ckpt"]) == Path(tiny_checkpoints["slice2d"]).resolve()
    import re

    said = re.search(
        r"about the y plane \(eval.symmetry\) at (the \d+ scored conditions whose heading it holds at|none of)", text
    )
    assert said, text[:2000]
    assert r["rows"][0]["fingerprint"].endswith("-slices-mirrory")


def test_a_mirror_that_holds_at_no_scored_heading_says_it_changed_nothing():
    from evaluation.report.summary_text import inference_text

    text = inference_text({"symmetry": ("y", "z"), "symmetry_applied": {"y": 0, "z": 22}})
    assert (
        "about the y plane (eval.symmetry) at none of the scored conditions (it holds at "
        "heading 0 only): no field was changed by it" in text
    )
    assert "about the z plane (eval.symmetry) at the 22 scored conditions whose heading it holds at" in text


def test_planes_coarser_than_the_volume_are_refused():
    from surrogates.inference.pipeline import SurrogatePipeline

    # the shipped synthetic slice model is 64^2, the grown model 128^3: upsampled planes would blur it
    with pytest.raises(
        ValueError,
        match=r"patchgan_grown.*impose_slices: the slice model's planes are 64\^2, coarser than the 128\^3 volume",
    ):
        SurrogatePipeline("checkpoints/slice2d/model.ckpt", "checkpoints/patchgan_grown/model.ckpt", impose_slices=True)
    SurrogatePipeline("checkpoints/slice2d/model.ckpt", "checkpoints/patchgan_grown/model.ckpt")  # without it: as ever


def test_the_symmetry_is_read_off_conditions_that_are_not_scored():
    from evaluation.run import _symmetry_witnesses

    splits = np.array(["train", "val", "test", "train"], dtype=object)
    assert list(_symmetry_witnesses(splits, np.array([2]), "d.h5")) == [0, 3]  # the training ones
    unseen = np.array(["unseen"] * 4, dtype=object)  # checkpoints trained on another dataset
    assert list(_symmetry_witnesses(unseen, np.array([0, 1]), "d.h5")) == [2, 3]
    with pytest.raises(
        ValueError, match=r"d.h5 \(eval.symmetry\): every condition is scored here and none was trained on"
    ):
        _symmetry_witnesses(unseen, np.arange(4), "d.h5")
