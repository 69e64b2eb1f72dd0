import numpy as np
import pytest

import torch

from planning import FieldThresholds, path_metrics, plan, sample_starts, waypoint_path_metrics
from surrogates.data import load_dataset
from planning import voxel_to_metres
from surrogates.models.path_nn import PathDataModule, PathNNModule, resample_path
from surrogates.training.fit import train
from tests.conftest import run_checkpoint
from tests.hydra_utils import compose_cfg

pytestmark = pytest.mark.slow  # minutes on a 2-core CPU: runs in CI (make test), not in -m "not slow"


def test_resample_keeps_ends_and_spacing():
    p = np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0]], float)
    r = resample_path(p, 8)
    assert np.allclose(r[0], p[0]) and np.allclose(r[-1], p[-1])
    seg = np.linalg.norm(np.diff(r, axis=0), axis=1)
    assert seg.sum() <= 7.0 + 1e-9 and np.allclose(seg[:2], 1.0)


def test_exact_paths_scored_as_waypoints_match_path_metrics(small_dataset):
    ds = load_dataset(small_dataset)
    i = int(np.flatnonzero(ds.angle == 40)[0])
    truth = ds.velocity[i]
    starts = sample_starts(ds.solid, 12, seed=1)
    thr = FieldThresholds.of(truth, ds.solid, float(ds.speed[i]))
    res = plan(truth, ds.solid, ds.goal_index, starts, ds.voxel_m)
    for p in res.paths:
        exact = path_metrics(p, truth, ds.solid, ds.voxel_m, float(ds.speed[i]), thresholds=thr)
        w = resample_path(voxel_to_metres(p, ds.origin_m, ds.voxel_m), 130)
        m = waypoint_path_metrics(
            w, truth, ds.solid, ds.origin_m, ds.voxel_m, float(ds.speed[i]), p[0], p[-1], thresholds=thr
        )
        # rasterised back onto the lattice, the resampled optimal path is a lattice path again:
        # never cheaper than the optimum, and within a few percent of it
        assert not m.collision
        assert m.energy_j >= exact.energy_j * (1 - 1e-9)
        assert m.energy_j == pytest.approx(exact.energy_j, rel=0.05)
        assert m.length_m == pytest.approx(exact.length_m, rel=0.05)


def test_training_reduces_imitation_loss(small_dataset, tmp_path):
    ov = [
        "experiment=path_nn",
        "model.planner=cfd",
        "data.resolution=32",
        f"data.path={small_dataset}",
        f"data.cache_dir={tmp_path}",
        "data.build_if_missing=false",
        "data.extra_starts=12",
        "data.batch_size=64",
        "trainer.max_epochs=15",
        f"paths.root_dir={tmp_path}",
        "~logger",
    ]
    cfg = compose_cfg(overrides=ov)
    dm = PathDataModule(**{k: v for k, v in cfg.data.items() if k != "_target_"})
    dm.prepare_data()
    dm.setup()
    model = PathNNModule(planner="cfd")
    batch = next(iter(dm.train_dataloader()))
    with torch.no_grad():
        before = float(model._loss(batch))
    _, objs = train(cfg)
    trained = objs["model"].eval()
    with torch.no_grad():
        after = float(trained._loss(batch))
    assert after < 0.7 * before
    assert run_checkpoint(tmp_path, "cfd_nn").exists()


def test_a_recorded_split_decides_the_trajectories_conditions_and_their_cache(small_dataset, tmp_path):
    """experiment=path_nn_rans: the RANS split file, not the fractions, picks the conditions."""
    import json

    from surrogates.data.dataset import load_dataset

    with load_dataset(small_dataset) as ds:
        pairs = [[float(s), float(a)] for s, a in zip(ds.speed, ds.angle)]
    split = tmp_path / "split.json"
    split.write_text(json.dumps({"train": pairs[:-2], "val": pairs[-2:-1], "test": pairs[-1:]}))
    cfg = compose_cfg(
        overrides=[
            "experiment=path_nn_rans",
            "model.planner=current",
            "data.resolution=32",
            f"data.path={small_dataset}",
            f"data.split_file={split}",
            f"data.cache_dir={tmp_path}",
            f"paths.root_dir={tmp_path}",
        ]
    )
    assert cfg.data.build_if_missing is False and cfg.task_name == "rans"
    dm = PathDataModule(**{k: v for k, v in cfg.data.items() if k != "_target_"})
    with load_dataset(small_dataset) as ds:
        got = dm.split_indices(ds.speed, ds.angle)
    assert list(got["val"]) == [len(pairs) - 2] and list(got["test"]) == [len(pairs) - 1]
    rec = dm.conditions_record()
    assert rec["test"] == pairs[-1:] and len(rec["train"]) == len(pairs) - 2
    name = dm._cache("train").name
    split.write_text(json.dumps({"train": pairs[1:-1], "val": pairs[:1], "test": pairs[-1:]}))
    assert dm._cache("train").name != name  # another split file: another cache
