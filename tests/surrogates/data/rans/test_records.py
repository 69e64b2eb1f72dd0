"""Records keep their paths and their row's kind; reports read them instead of planning again."""

import numpy as np
import pytest

import planning
from evaluation.report.aggregate import Aggregate
from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.score.records import decode_paths, encode_paths
from evaluation.score.sources import BASELINE, FIELD, CurrentSource, TruthSource


def test_paths_round_trip_exactly(rng):
    shape = (33, 17, 20)
    paths = [np.column_stack([rng.integers(0, s, n) for s in shape]) for n in (1, 7, 250)]
    back = decode_paths(encode_paths(paths, shape))
    assert len(back) == 3 and all(np.array_equal(a, b) for a, b in zip(paths, back))
    assert decode_paths(encode_paths([], shape)) == []


@pytest.fixture(scope="module")
def oracle_records(small_dataset, tmp_path_factory):
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=6, tie_break_samples=1)
    sources = [TruthSource(), CurrentSource()]
    cache = tmp_path_factory.mktemp("cache")
    run_benchmark(settings, sources, cache, [0, 5], progress=False)
    return settings, load_records(settings, sources, cache, [0, 5])


def test_records_keep_the_paths_the_scores_came_from(oracle_records, small_dataset):
    from surrogates.data import load_dataset

    settings, records = oracle_records
    ds = load_dataset(small_dataset)
    cfd = next(r for r in records if r.planner == "cfd" and r.index == 5)
    paths = decode_paths(cfd.paths)
    assert len(paths) == cfd.n_starts == 6
    for p, s, e in zip(paths, cfd.starts, cfd.energy_j):
        assert p[0].tolist() == s.tolist() and p[-1].tolist() == list(ds.goal_index)
        assert planning.path_metrics(
            p, ds.velocity[5], ds.solid, ds.voxel_m, float(ds.speed[5])
        ).energy_j == pytest.approx(e, rel=1e-12)
    # the oracle that plans on the truth took the same paths as cfd
    oracle = next(r for r in records if r.planner == "oracle_truth" and r.index == 5)
    assert all(np.array_equal(a, b) for a, b in zip(decode_paths(oracle.paths), paths))


def test_one_notion_of_a_rows_kind(oracle_records):
    _, records = oracle_records
    agg = Aggregate(records)
    assert agg.kind["current"] == agg.kind["cfd"] == BASELINE and agg.kind["oracle_truth"] == FIELD
    assert agg.surrogates() == ["oracle_truth", "oracle_current"]
    assert not any(agg.can_collide(p) for p in agg.planners)


def test_example_figures_read_paths_and_never_plan(oracle_records, small_dataset, tmp_path, monkeypatch):
    from evaluation.report.examples import example_trajectories
    from surrogates.data import load_dataset

    _, records = oracle_records
    drawn = {}

    def no_planning(*a, **k):
        raise AssertionError("the report planned again")

    monkeypatch.setattr(planning, "plan", no_planning)
    monkeypatch.setattr(
        "evaluation.report.figures.trajectory_figure", lambda truth, solid, paths, title, out: drawn.update(paths)
    )
    ds = load_dataset(small_dataset)
    example_trajectories(
        ds,
        records,
        [TruthSource(), CurrentSource()],
        [(float(ds.speed[5]), float(ds.angle[5]))],
        tmp_path / "figures",
        among=[0, 5],
        n_shown=3,
    )
    assert set(drawn) == {"current", "cfd", "oracle_truth", "oracle_current"}
    assert all(len(p) == 3 for p in drawn.values())


def test_reconstruction_scores_fall_back_to_the_cpu_when_no_gpu_is_asked(small_dataset, tmp_path):
    """eval.device=auto on a machine without CUDA resolves to the CPU, and the scores computed
    there are the default path's, to the bit."""
    import torch

    from evaluation.score.reconstruction import field_scores
    from evaluation.score.selection import resolve_device
    from surrogates.data import load_dataset

    if not torch.cuda.is_available():
        assert resolve_device("auto") == "cpu"
    ds = load_dataset(small_dataset)
    truth = ds.velocity[3] / ds.speed[3]
    pred = truth * 1.01
    wake = np.zeros(truth.shape, bool)
    wake[20:] = True
    assert field_scores(pred, truth, ds.solid, wake) == field_scores(
        pred, truth, ds.solid, wake, device=resolve_device("cpu")
    )


def test_a_retrained_fid_encoder_under_the_same_name_is_a_new_cache_key(small_dataset, tmp_path):
    import os

    from evaluation.score.cache import cache_path

    enc = tmp_path / "fid" / "model.ckpt"
    enc.parent.mkdir()
    enc.write_bytes(b"encoder one")
    settings = BenchmarkSettings(dataset=str(small_dataset), fid_encoder=str(enc))
    key = lambda: cache_path(tmp_path, settings, 3, 2.0, 20.0, "patchgan", "abc", True)  # noqa: E731
    first = key()
    enc.write_bytes(b"encoder two, retrained")
    os.utime(enc, ns=(1, 10**18))
    assert key() != first
    # planning-only records do not depend on the encoder at all
    assert cache_path(tmp_path, settings, 3, 2.0, 20.0, "cfd", "cfd", False) == cache_path(
        tmp_path, BenchmarkSettings(dataset=str(small_dataset)), 3, 2.0, 20.0, "cfd", "cfd", False
    )


def test_a_record_is_typed_frozen_and_refuses_unknown_or_missing_keys(oracle_records):
    import dataclasses

    from evaluation.score.records import Record

    _, records = oracle_records
    r = records[0]
    e = r.to_entry()
    back = Record.from_entry(e)
    assert (
        np.array_equal(back.energy_j, r.energy_j)
        and np.array_equal(back.starts, r.starts)
        and back.planner == r.planner
    )
    assert r.high_velocity_cells.dtype == np.int64 and r.collision.dtype == bool and r.starts.shape == (r.n_starts, 3)
    with pytest.raises(ValueError, match=r"x\.json: unknown key\(s\) \['bogus'\]"):
        Record.from_entry({**e, "bogus": 1}, "x.json")
    del e["energy_j"]
    with pytest.raises(ValueError, match=r"x\.json: key\(s\) \['energy_j'\] missing"):
        Record.from_entry(e, "x.json")
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.planner = "other"
    with pytest.raises(KeyError, match="expected one of"):
        r.per_start("collision")
