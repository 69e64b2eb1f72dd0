import math

import numpy as np
import pytest

from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.report.bins import Bins
from evaluation.run import evaluate
from evaluation.score.sources import CurrentSource, TruthSource
from evaluation.report.aggregate import Aggregate
from evaluation.report.benefit import benefit_recovered
from evaluation.report.tables import benefit_table
from tests.hydra_utils import compose_cfg

pytestmark = pytest.mark.slow  # minutes on a 2-core CPU: runs in CI (make test), not in -m "not slow"


def eval_cfg(dataset, run_dir, *extra):
    """Baselines only unless ``extra`` names checkpoints (the shipped defaults are left out)."""
    base = {
        "resolution": "32",
        "dataset": str(dataset),
        "eval.run_dir": str(run_dir),
        "eval.n_jobs": "1",
        "eval.progress": "false",
        "eval.timing_repeats": "2",
        "ckpt": "[]",
        "fid_encoder": "null",
        "path_nn.current_nn": "null",
        "path_nn.cfd_nn": "null",
    }
    for e in extra:
        k, _, v = e.partition("=")
        base[k] = v
    return compose_cfg("evaluate", overrides=[f"{k}={v}" for k, v in base.items()])


def test_oracle_sources_recover_exactly_100_and_0_percent(small_dataset, tmp_path):
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=12)
    sources = [TruthSource(), CurrentSource()]
    idx = list(range(12))
    run_benchmark(settings, sources, tmp_path, idx, progress=False)
    agg = Aggregate(load_records(settings, sources, tmp_path, idx), Bins())
    t = benefit_table(agg)
    cols = t.columns
    defined = 0
    for row in t.rows:
        for metric in ("energy_j", "high_velocity_cells"):
            truth = row[cols.index(f"oracle_truth {metric}")]
            cur = row[cols.index(f"oracle_current {metric}")]
            if not math.isnan(truth):
                defined += 1
                assert truth == 100.0 and cur == 0.0
    assert defined > 0


def test_benefit_undefined_within_noise():
    rng = np.random.default_rng(0)
    cur = rng.normal(100, 5, 200)
    cfd = cur + rng.normal(0, 5, 200)  # no real benefit, only noise
    assert not benefit_recovered(cur, cfd, cur).defined
    b = benefit_recovered(cur, cur - 10.0, cur - 5.0)
    assert b.defined and b.value == pytest.approx(0.5)


def test_end_to_end_with_trained_checkpoints_and_resume(small_dataset, tiny_checkpoints, tmp_path):
    run = tmp_path / "run"
    extra = [
        f"slice_ckpt={tiny_checkpoints['slice2d']}",
        f"ckpt=[{tiny_checkpoints['patchgan']},{tiny_checkpoints['gan2d3d_sa']}]",
        "fid_encoder=null",
    ]
    r1 = evaluate(eval_cfg(small_dataset, run, *extra))
    assert r1["benchmark"]["computed"] > 0
    rows = {r["row"]: r for r in r1["rows"]}  # which file and sha each row came from (issue 40)
    assert rows["patchgan"]["files"][-1].endswith(".ckpt") and len(rows["patchgan"]["fingerprint"]) >= 12
    assert r1["dataset"]["source"].startswith("synthetic") and len(r1["dataset"]["sha1"]) == 12
    report = run / "report" / "patchgan+gan2d3d_sa"
    assert "fingerprint" in (report / "summary.md").read_text()
    for stem in (
        "headline",
        "table_energy_j",
        "table_benefit_recovered",
        "table_reconstruction_vs_utility",
        "table_correlation",
        "table_timing",
    ):
        for ext in ("csv", "md", "tex"):
            assert (report / "tables" / f"{stem}.{ext}").stat().st_size > 0
    assert (report / "summary.md").read_text().count("Benefit recovered") >= 1
    assert len(list((report / "figures").glob("*.png"))) >= 5
    if __import__("importlib").util.find_spec("vtk"):
        assert list((report / "vtk").glob("field_*_patchgan.vti")) and list((report / "vtk").glob("paths_*.vtp"))
    import csv

    rows = list(csv.DictReader(open(report / "trajectories.csv")))
    # the tiny checkpoints train on 10 of the 12 conditions, validate on 1 and hold 1 out: the
    # tables are on the held-out one, the side-by-side headline adds the 10 training ones
    # held out: current, cfd, paper A*, two surrogates; training: the same without the paper A*
    # (its gap table is on the held-out conditions alone)
    assert len(rows) == 36 * 5 + 10 * 36 * 4
    assert {r["split"] for r in rows if r["planner"] == "cfd_paper_astar"} == {"test"}
    assert {r["split"] for r in rows} == {"test", "train"}
    assert sum(r["split"] == "test" for r in rows) == 36 * 5
    assert r1["n_conditions"]["planned"] == 1 and r1["n_conditions"]["comparison"] == 10
    head = (report / "tables" / "headline_benefit.md").read_text()
    assert "held-out: conditions" in head and "training: conditions" in head
    ut = {r[0]: r for r in r1["tables"]["table_reconstruction_vs_utility"]}
    assert set(ut) == {"patchgan", "gan2d3d_sa"}
    assert all(np.isfinite(ut[n][1]) and ut[n][2] > 0 for n in ut)  # MSE, PSNR present

    # wall-clock tables are re-measured for recomputed conditions; every metric table must match
    timed = ("table_timing", "table_search_seconds")
    before = {p.name: p.read_text() for p in (report / "tables").glob("*.csv") if p.stem not in timed}
    # an interrupted run: some cached results lost
    lost = sorted((run / "cache" / "patchgan").glob("*.json"))[:3]
    for p in lost:
        p.unlink()
    r2 = evaluate(eval_cfg(small_dataset, run, *extra))
    assert r2["benchmark"]["computed"] == 3
    after = {p.name: p.read_text() for p in (report / "tables").glob("*.csv") if p.stem not in timed}
    assert len(after) >= 8
    assert before == after

    # an extrapolation study compares the held-out range with the in-distribution val conditions
    r3 = evaluate(eval_cfg(small_dataset, run, *extra, "eval.compare_split=val"))
    assert r3["n_conditions"]["planned"] == 1 and r3["n_conditions"]["comparison"] == 1
    head = (report / "tables" / "headline_benefit.md").read_text()
    assert "in-distribution (val): conditions" in head and "training: conditions" not in head
    assert "all angles" in head
    with pytest.raises(ValueError, match="eval.compare_split"):
        evaluate(eval_cfg(small_dataset, run, *extra, "eval.compare_split=test"))
    assert (
        "Reconstruction (held-out conditions" in (report / "tables" / "table_reconstruction_vs_utility.md").read_text()
    )
    # scored on the validation conditions: every reconstruction table says so
    r_val = evaluate(eval_cfg(small_dataset, run, *extra, "eval.conditions=val", "eval.compare_train=false"))
    # ... and the fields are scored on the validation condition itself, not on the held-out one
    assert r_val["n_conditions"]["reconstruction"] == 1
    mse = lambda r: {row[0]: row[1] for row in r["tables"]["table_reconstruction_vs_utility"]}["patchgan"]  # noqa: E731
    assert np.isfinite(mse(r_val)) and mse(r_val) != mse(r1)
    for stem in ("table_reconstruction_vs_utility", "table_correlation"):
        text = (report / "tables" / f"{stem}.md").read_text()
        assert "(val conditions" in text and "held-out" not in text, stem
    # an ensemble scored beside the validation conditions: its spread-regret table on those too
    r4 = evaluate(
        eval_cfg(
            small_dataset,
            run,
            *extra,
            "eval.compare_split=val",
            f"+ensemble.pair.ckpt=[{tiny_checkpoints['patchgan']},{tiny_checkpoints['gan2d3d_sa']}]",
        )
    )
    assert "table_ensemble_uncertainty_val" in r4["tables"] and "table_ensemble_uncertainty" in r4["tables"]
    (val_row,) = [r for r in r4["tables"]["table_ensemble_uncertainty_val"] if r[0] == "pair.expected_energy"]
    assert val_row[1] == 2 and val_row[2] == 36  # two members, the val condition's 36 trajectories


def test_shards_then_aggregate(small_dataset, tmp_path):
    run = tmp_path / "run"
    for s in ("0/2", "1/2"):
        r = evaluate(eval_cfg(small_dataset, run, f"eval.shard={s}", "eval.paper_heuristic=false"))
        assert "tables" not in r
    final = evaluate(eval_cfg(small_dataset, run, "eval.paper_heuristic=false"))
    assert final["benchmark"]["computed"] == 0
    assert (run / "report" / "baselines" / "tables" / "headline.md").exists()
    # the aggregate of the shards equals one unsharded run, table for table
    single = evaluate(eval_cfg(small_dataset, tmp_path / "single", "eval.paper_heuristic=false"))
    assert single["benchmark"]["computed"] > 0
    timed = ("table_timing", "table_search_seconds")
    text = lambda root: {
        p.name: p.read_text() for p in (root / "report" / "baselines" / "tables").glob("*.csv") if p.stem not in timed
    }  # noqa: E731
    assert text(run) == text(tmp_path / "single") and len(text(run)) >= 6


def test_bad_inputs(small_dataset, tmp_path):
    with pytest.raises(FileNotFoundError, match="matches no checkpoint"):
        evaluate(eval_cfg(small_dataset, tmp_path, "ckpt=[/nonexistent/*.ckpt]"))
    with pytest.raises(ValueError, match="eval.shard"):
        evaluate(eval_cfg(small_dataset, tmp_path, "eval.shard=3/2"))
    with pytest.raises(ValueError, match="no condition"):
        evaluate(eval_cfg(small_dataset, tmp_path, "eval.speeds='9:9:1'"))


def test_parallel_jobs_match_serial(small_dataset, tmp_path):
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=6)
    idx = [0, 5, 11]
    run_benchmark(settings, [], tmp_path / "a", idx, n_jobs=1, progress=False)
    run_benchmark(settings, [], tmp_path / "b", idx, n_jobs=2, progress=False)
    a = load_records(settings, [], tmp_path / "a", idx)
    b = load_records(settings, [], tmp_path / "b", idx)
    strip = lambda r: {k: v for k, v in r.to_entry().items() if k not in ("search_seconds", "field_seconds")}  # noqa: E731
    assert [strip(r) for r in a] == [strip(r) for r in b]


def test_comparison_conditions_skip_the_paper_astar(small_dataset, tmp_path):
    """A condition scored only for the side-by-side headline gets no paper-A* row (its gap table
    is on the held-out conditions); the held-out ones keep it, and loading asks for neither more
    nor less."""
    from evaluation.score.benchmark import COMPARISON_SKIPS
    from evaluation.score.sources import PAPER_ASTAR

    assert PAPER_ASTAR in COMPARISON_SKIPS
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=6, paper_heuristic=True, tie_break_samples=1)
    held_out, comparison = [0, 5], [7, 11]
    run_benchmark(settings, [], tmp_path, held_out + comparison, progress=False, comparison_indices=comparison)
    recs = load_records(settings, [], tmp_path, held_out + comparison, comparison_indices=comparison)
    rows = {(r.index, r.planner) for r in recs}
    assert {(i, PAPER_ASTAR) for i in held_out} <= rows
    assert not {(i, PAPER_ASTAR) for i in comparison} & rows
    assert {(i, "cfd") for i in comparison} <= rows and {(i, "current") for i in comparison} <= rows
    with pytest.raises(FileNotFoundError, match=PAPER_ASTAR):
        load_records(settings, [], tmp_path, held_out + comparison)
