"""The Reynolds-similarity baseline: the nearest training heading, then speed, rescaled by U / U'."""

import json

import numpy as np
import pytest

from studies.similarity_baseline import SimilaritySource, nearest_condition, similarity_field


def test_the_nearest_heading_comes_before_the_nearest_speed():
    speed = np.array([2.0, 4.9, 1.0, 3.0])
    angle = np.array([10.0, 20.0, 30.0, 30.0])
    assert nearest_condition(5.0, 29.0, speed, angle) == 3  # 30 deg beats 20 deg at 4.9 m/s
    assert nearest_condition(1.2, 30.0, speed, angle) == 2
    assert nearest_condition(4.0, 12.0, speed, angle) == 0
    with pytest.raises(ValueError, match="no training conditions"):
        nearest_condition(1.0, 0.0, np.array([]), np.array([]))


def test_the_field_is_rescaled_by_the_speed_ratio():
    v = np.full((2, 2, 2), 1.5, np.float32)
    np.testing.assert_allclose(similarity_field(3.0, v, 1.5), 3.0)
    with pytest.raises(ValueError, match="> 0 m/s"):
        similarity_field(3.0, v, 0.0)


def test_the_row_reads_only_training_conditions(small_dataset, tmp_path):
    """Asked for a validation condition, it answers with a training one rescaled, never the truth."""
    from surrogates.data.dataset import load_dataset

    ds = load_dataset(small_dataset)
    speed, angle = np.asarray(ds.speed, float), np.asarray(ds.angle, float)
    vel = [np.asarray(ds.velocity[i], np.float32) for i in range(len(speed))]
    solid = np.asarray(ds.solid)
    ds.close()
    n = len(speed)
    pairs = [[float(s), float(a)] for s, a in zip(speed, angle)]
    split = {"train": pairs[: n - 2], "val": pairs[n - 2 : n - 1], "test": pairs[n - 1 :]}
    sf = tmp_path / "split.json"
    sf.write_text(json.dumps(split))
    src = SimilaritySource(dataset=str(small_dataset), split_file=str(sf))
    q = n - 2
    out, _ = src.predict(speed[q], angle[q], vel[q].shape[0], vel[q], solid)
    k = nearest_condition(speed[q], angle[q], speed[: n - 2], angle[: n - 2])
    expected = np.where(solid, 0.0, vel[k] * np.float32(speed[q] / speed[k]))
    np.testing.assert_allclose(out, expected, rtol=1e-6)
    assert not np.allclose(out, vel[q])
    with pytest.raises(ValueError, match="training conditions"):
        src.predict(speed[0], angle[0], vel[0].shape[0], vel[0], solid)


def test_bracketing_headings():
    from studies.similarity_baseline import bracketing_headings

    h = np.array([0.0, 10.0, 10.0, 30.0])
    assert bracketing_headings(10.0, h) == (10.0, 10.0, 1.0)
    assert bracketing_headings(15.0, h) == (10.0, 30.0, 0.75)
    assert bracketing_headings(45.0, h) == (30.0, 30.0, 1.0)
    assert bracketing_headings(-3.0, h) == (0.0, 0.0, 1.0)


def test_the_interpolated_row_blends_the_bracketing_headings(small_dataset, tmp_path):
    from surrogates.data.dataset import load_dataset

    ds = load_dataset(small_dataset)
    speed, angle = np.asarray(ds.speed, float), np.asarray(ds.angle, float)
    solid = np.asarray(ds.solid)
    pairs = [[float(s), float(a)] for s, a in zip(speed, angle)]
    sf = tmp_path / "split.json"
    sf.write_text(json.dumps({"train": [p for p in pairs if p[1] != 20.0], "test": [p for p in pairs if p[1] == 20.0]}))
    q = int(np.flatnonzero((angle == 20.0) & (speed == 2.0))[0])
    lo, hi = (int(np.flatnonzero((angle == a) & (speed == 2.0))[0]) for a in (0.0, 40.0))
    expected = np.where(
        solid, 0.0, 0.5 * np.asarray(ds.velocity[lo], np.float32) + 0.5 * np.asarray(ds.velocity[hi], np.float32)
    )
    truth = np.asarray(ds.velocity[q], np.float32)
    ds.close()
    out, _ = SimilaritySource(dataset=str(small_dataset), split_file=str(sf), mode="interpolated").predict(
        2.0, 20.0, 32, truth, solid
    )
    np.testing.assert_allclose(out, expected, rtol=1e-6)
    with pytest.raises(ValueError, match="mode"):
        SimilaritySource(dataset=str(small_dataset), split_file=str(sf), mode="cubic")


def test_the_rows_run_inside_evaluate_and_report(small_dataset, tiny_checkpoints, tmp_path):
    """The study's rows go through evaluate.py's own benchmark, passed as an argument (nothing
    patched): on a held-out condition whose speed differs from a trained one at the same heading,
    the lookup scores a benefit."""
    import evaluation.run as run
    from evaluation.run import evaluate
    from studies.similarity_baseline import similarity_rows
    from surrogates.checkpoints.loading import checkpoint_conditions
    from tests.hydra_utils import compose_cfg

    rec = checkpoint_conditions(tiny_checkpoints["patchgan"])
    sf = tmp_path / "split.json"
    sf.write_text(json.dumps({k: rec[k] for k in ("train", "val", "test")}))
    before = run.checkpoint_sources
    cfg = compose_cfg(
        "evaluate",
        overrides=[
            "resolution=32",
            f"dataset={small_dataset}",
            f"eval.run_dir={tmp_path / 'eval'}",
            "eval.n_jobs=1",
            "eval.progress=false",
            f"slice_ckpt={tiny_checkpoints['slice2d']}",
            f"ckpt=[{tiny_checkpoints['patchgan']}]",
            "fid_encoder=null",
            "path_nn.current_nn=null",
            "path_nn.cfd_nn=null",
            "eval.n_starts=4",
            "eval.compare_train=false",
            "eval.paper_heuristic=false",
            "eval.tie_break_samples=0",
            "eval.bootstrap=20",
        ],
    )
    result = evaluate(cfg, extra_rows=similarity_rows(str(small_dataset), str(sf)))
    assert run.checkpoint_sources is before
    from pathlib import Path

    headline = (Path(result["report"]) / "tables" / "headline_intervals.md").read_text()
    assert "similarity_nearest" in headline and "similarity_interpolated" in headline
