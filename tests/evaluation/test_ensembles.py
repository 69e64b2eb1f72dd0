"""Ensemble rows: the expected-energy identity, fingerprints, and the uncertainty table."""

import itertools

import numpy as np
import pytest

from evaluation.score.ensembles import EnsembleSource, combine_members, ensemble_sources
from planning import energy_cost, plan


def _simple_paths(shape, start, goal):
    """Every simple 26-connected path from start to goal on a small grid (brute force)."""
    steps = [d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)]
    out = []

    def walk(path, seen):
        u = path[-1]
        if u == goal:
            out.append(np.array(path))
            return
        for d in steps:
            w = tuple(a + b for a, b in zip(u, d))
            if all(0 <= c < n for c, n in zip(w, shape)) and w not in seen:
                seen.add(w)
                path.append(w)
                walk(path, seen)
                path.pop()
                seen.discard(w)

    walk([start], {start})
    return out


def test_planning_on_the_expected_energy_field_minimises_the_members_mean_energy(rng):
    shape, start, goal = (2, 2, 2), (0, 0, 0), (1, 1, 1)
    members = rng.uniform(0.5, 3.0, (4, *shape))
    paths = _simple_paths(shape, start, goal)
    assert len(paths) == 1957  # every simple path of the complete graph on 8 voxels
    mean_energy = lambda p: np.mean([energy_cost(p, m, 2.0) for m in members])  # noqa: E731
    best = min(mean_energy(p) for p in paths)
    solid = np.zeros(shape, bool)
    chosen = plan(combine_members(members, "expected_energy").astype(np.float64), solid, goal, [start], 2.0).paths[0]
    assert mean_energy(chosen) == pytest.approx(best, rel=1e-6)
    # the mean field is not the same planner: on these members it does no better, often worse
    by_mean = plan(combine_members(members, "mean_field").astype(np.float64), solid, goal, [start], 2.0).paths[0]
    assert mean_energy(by_mean) >= best * (1 - 1e-6)
    # and the identity itself: a path's energy on sqrt(mean v^2) is its mean member energy
    field = np.sqrt((members**2).mean(0))
    assert energy_cost(chosen, field, 2.0) == pytest.approx(mean_energy(chosen), rel=1e-12)


def test_combines_per_voxel():
    m = np.stack([np.full((2, 2, 2), 1.0), np.full((2, 2, 2), 3.0)])
    assert np.allclose(combine_members(m, "mean_field"), 2.0)
    assert np.allclose(combine_members(m, "expected_energy"), np.sqrt(5.0))
    assert np.allclose(combine_members(m, "risk_q90"), np.sqrt(1 + 0.9 * 8))
    with pytest.raises(ValueError, match="combine"):
        combine_members(m, "median")
    # v^2 = 1 and 9: mean 5, std (ddof 1) 5.66; q = 0 is expected_energy, q = 1 adds one spread
    assert np.allclose(combine_members(m, "calibrated_upper", 0.0), np.sqrt(5.0))
    assert np.allclose(combine_members(m, "calibrated_upper", 1.0), np.sqrt(5.0 + np.std([1.0, 9.0], ddof=1)))
    with pytest.raises(ValueError, match="calibrated_q"):
        combine_members(m, "calibrated_upper")


def test_the_calibrated_row_needs_its_quantile_and_keys_its_cache_by_it(tiny_checkpoints):
    ck = [str(tiny_checkpoints["patchgan"])]
    with pytest.raises(ValueError, match="calibrated_q=None: combine calibrated_upper needs"):
        ensemble_sources({"e": {"ckpt": ck, "combine": ["calibrated_upper"]}}, str(tiny_checkpoints["slice2d"]))
    with pytest.raises(ValueError, match="calibrated_q='x'"):
        ensemble_sources({"e": {"ckpt": ck, "calibrated_q": "x"}}, str(tiny_checkpoints["slice2d"]))
    # without a quantile the default rows leave it out; with one they include it
    assert [r.name for r in ensemble_sources({"e": {"ckpt": ck}}, str(tiny_checkpoints["slice2d"]))] == [
        "e.expected_energy",
        "e.mean_field",
        "e.risk_q90",
    ]
    a, b = (
        ensemble_sources(
            {"e": {"ckpt": ck, "calibrated_q": q, "combine": ["calibrated_upper"]}}, str(tiny_checkpoints["slice2d"])
        )[0]
        for q in (1.3, 2.0)
    )
    assert a.name == "e.calibrated_upper" and a.fingerprint != b.fingerprint


def test_fingerprint_changes_with_any_member_and_names_its_rows(tiny_checkpoints, tmp_path):
    import shutil

    a = tmp_path / "a.ckpt"
    b = tmp_path / "b.ckpt"
    shutil.copy(tiny_checkpoints["patchgan"], a)
    shutil.copy(tiny_checkpoints["patchgan"], b)
    spec = {"snap": {"ckpt": [str(tmp_path / "*.ckpt")], "combine": ["expected_energy", "mean_field"]}}
    rows = ensemble_sources(spec, str(tiny_checkpoints["slice2d"]))
    assert [r.name for r in rows] == ["snap.expected_energy", "snap.mean_field"]
    assert len({r.fingerprint for r in rows}) == 2 and all(r.volume_ckpts == (str(a), str(b)) for r in rows)
    before = rows[0].fingerprint
    # a retrained member (other bytes) is another ensemble: its cache entries are not reused
    shutil.copy(tiny_checkpoints["gan2d3d_sa"], b)
    assert ensemble_sources(spec, str(tiny_checkpoints["slice2d"]))[0].fingerprint != before
    # so are more latent samples
    spec["snap"]["latents"] = 3
    assert ensemble_sources(spec, str(tiny_checkpoints["slice2d"]))[0].fingerprint != before


def test_bad_ensemble_specs_are_named(tiny_checkpoints, tmp_path):
    s = str(tiny_checkpoints["slice2d"])
    with pytest.raises(FileNotFoundError, match="ensemble.e.ckpt"):
        ensemble_sources({"e": {"ckpt": [str(tmp_path / "none*.ckpt")]}}, s)
    with pytest.raises(ValueError, match="unknown key"):
        ensemble_sources({"e": {"ckpt": [str(tiny_checkpoints["patchgan"])], "members": 3}}, s)
    with pytest.raises(ValueError, match="latents"):
        EnsembleSource("e.expected_energy", s, (str(tiny_checkpoints["patchgan"]),), latents=0)


def test_members_differ_by_latent_and_records_keep_member_energies(tiny_checkpoints, small_dataset, tmp_path):
    from evaluation.report.aggregate import Aggregate
    from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
    from evaluation.report.uncertainty import spread_and_regret

    rows = ensemble_sources(
        {"z": {"ckpt": [str(tiny_checkpoints["patchgan"])], "latents": 3, "combine": ["expected_energy"]}},
        str(tiny_checkpoints["slice2d"]),
    )
    fields, _ = rows[0].member_fields(2.0, 20.0, 32)
    assert fields.shape == (3, 32, 32, 32) and not np.array_equal(fields[0], fields[1])
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=4, tie_break_samples=0)
    run_benchmark(settings, rows, tmp_path, [0, 7], progress=False)
    recs = load_records(settings, rows, tmp_path, [0, 7])
    rec = next(r for r in recs if r.planner == "z.expected_energy")
    assert rec.member_energy_j.shape == (3, 4) and rec.n_members == 3
    d = spread_and_regret(Aggregate(recs), "z.expected_energy")
    assert (
        d["spread"].shape == (2, 4) and (d["spread"] >= 0).all() and (d["regret"] >= -1e-9).all()
    )  # cfd is the optimum
