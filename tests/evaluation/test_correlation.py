import numpy as np
import pytest
from scipy.stats import kendalltau, spearmanr

from evaluation.report.bootstrap import bootstrap_interval
from evaluation.report.correlation import SweepData, across_checkpoints, rank_correlation, within_checkpoints


def test_rank_correlation_matches_scipy_on_known_data(rng):
    x = rng.normal(size=40)
    y = 0.5 * x + rng.normal(size=40)
    assert rank_correlation(x, y) == pytest.approx(spearmanr(x, y).statistic, abs=1e-12)
    assert rank_correlation(x, y, "kendall") == pytest.approx(kendalltau(x, y).statistic, abs=1e-12)
    assert rank_correlation([1, 2, 3, 4], [2, 4, 6, 8]) == pytest.approx(1.0)
    assert rank_correlation([1, 2, 3, 4], [4, 3, 2, 1], "kendall") == pytest.approx(-1.0)
    assert np.isnan(rank_correlation([1, 2], [1, 2]))  # too few
    assert np.isnan(rank_correlation([1, 2, 3], [5, 5, 5]))  # constant
    assert rank_correlation([1, np.nan, 2, 3, 4], [1, 9, 2, 3, 4]) == pytest.approx(1.0)  # nan pairs dropped
    with pytest.raises(ValueError, match="method"):
        rank_correlation([1, 2, 3], [1, 2, 3], "pearson")


def _sweep(rng, n_ckpt=12, n_cond=30, noise=0.0, relation=True):
    """Checkpoints of rising quality: MSE falls and (when ``relation``) benefit rises with it."""
    quality = np.linspace(0, 1, n_ckpt)
    mse = (1.0 - 0.8 * quality)[:, None] * rng.uniform(0.8, 1.2, (n_ckpt, n_cond))
    cfd_gain = np.repeat(rng.uniform(5, 15, n_cond)[None], n_ckpt, 0)
    frac = (0.2 + 0.7 * quality if relation else rng.uniform(0.2, 0.9, n_ckpt))[:, None]
    gain = cfd_gain * (frac + noise * rng.normal(size=(n_ckpt, n_cond)))
    recon = {"mse": mse, "psnr": -10 * np.log10(mse)}
    util = {"energy_benefit": gain}
    regret = 10 * mse + rng.normal(0, 0.5, mse.shape)
    return SweepData([f"c{i}" for i in range(n_ckpt)], recon, {}, util, {"energy_benefit": cfd_gain}, regret), quality


def test_bootstrap_interval_contains_true_value_on_a_monotone_relation(rng):
    data, _ = _sweep(rng, noise=0.05)
    c = across_checkpoints(data, "mse", "energy_benefit", n_boot=300)
    assert c.value < -0.9  # lower error, more benefit
    assert c.low <= -0.99 and c.high < -0.7  # the true rank correlation is -1 and the interval holds it
    p = across_checkpoints(data, "psnr", "energy_benefit", "kendall", n_boot=300)
    assert p.value > 0.8 and p.high >= 0.99
    assert c.n_checkpoints == 12 and c.n_conditions == 30


def test_bootstrap_interval_is_wide_on_noise(rng):
    data, _ = _sweep(rng, noise=2.0, relation=False)
    c = across_checkpoints(data, "mse", "energy_benefit", n_boot=300)
    assert c.high - c.low > 0.6
    assert c.low < 0 < c.high


def test_bootstrap_interval_generic(rng):
    x = rng.normal(3.0, 1.0, 400)
    lo, hi = bootstrap_interval(lambda idx: x[idx].mean(), len(x), 500)
    assert lo < 3.0 < hi and hi - lo < 0.3


def test_within_checkpoint_view_pairs_each_checkpoint_with_its_own_regret(rng):
    """Checkpoint 0's regret rises with its MSE, checkpoint 1's falls: the view must keep them
    apart (a transposed or pooled pairing gives other signs), and set-level metrics (the Frechet
    distance) have no per-condition value."""
    mse = rng.uniform(0.1, 1.0, (2, 20))
    regret = np.stack([3 * mse[0] + 1, 5 - 2 * mse[1]])
    fd = (rng.normal(size=(2, 20, 4)), rng.normal(size=(2, 20, 4)))
    data = SweepData(
        ["rising", "falling"],
        {"mse": mse},
        {"fd": fd},
        {"energy_benefit": np.ones((2, 20))},
        {"energy_benefit": np.ones((2, 20))},
        regret,
    )
    assert within_checkpoints(data, "mse").tolist() == pytest.approx([1.0, -1.0])
    assert within_checkpoints(data, "mse", "kendall").tolist() == pytest.approx([1.0, -1.0])
    assert np.isnan(within_checkpoints(data, "fd")).all()


@pytest.mark.slow
def test_end_to_end_sweep_over_four_checkpoints(small_dataset, tmp_path):
    """Per-epoch checkpoints of two tiny runs (save_top_k=-1), one evaluate over the glob."""
    from evaluation.run import evaluate
    from surrogates.training.fit import train
    from tests.conftest import run_checkpoint
    from tests.hydra_utils import compose_cfg

    common = [
        f"data.path={small_dataset}",
        "data.resolution=32",
        "data.build_if_missing=false",
        "data.batch_size=2",
        "data.fractions=[0.5,0.25,0.25]",
        f"paths.root_dir={tmp_path}",
        "trainer.limit_train_batches=2",
        "trainer.limit_val_batches=1",
        "~logger",
    ]
    train(compose_cfg(overrides=["model=slice2d", "trainer.max_epochs=1", *common]))
    for model in ("patchgan", "gan2d3d_sa"):
        train(
            compose_cfg(
                overrides=[
                    f"model={model}",
                    "trainer.max_epochs=2",
                    "callbacks.model_checkpoint.save_top_k=-1",
                    *common,
                ]
            )
        )
    ckpts = sorted(tmp_path.glob("outputs/train/*/*/checkpoints/epoch*.ckpt"))
    ckpts = [c for c in ckpts if "slice2d" not in str(c)]
    assert len(ckpts) == 4
    cfg = compose_cfg(
        "evaluate",
        overrides=[
            "resolution=32",
            f"dataset={small_dataset}",
            f"eval.run_dir={tmp_path / 'sweep'}",
            "eval.n_jobs=1",
            "eval.progress=false",
            "eval.timing_repeats=1",
            "eval.bootstrap=50",
            "eval.paper_heuristic=false",
            "eval.compare_train=false",
            "eval.tie_break_samples=2",
            f"slice_ckpt={run_checkpoint(tmp_path, 'slice2d')}",
            f"ckpt='{tmp_path}/outputs/train/[pg]*/*/checkpoints/epoch*-step*.ckpt'",
            "fid_encoder=null",
            "path_nn.current_nn=null",
            "path_nn.cfd_nn=null",
        ],
    )
    out = evaluate(cfg)
    rows = {(r[0], r[1]): r for r in out["tables"]["table_correlation"]}
    assert len(out["summaries"]) == 4
    sp = rows[("mse", "energy_benefit")]
    out_cols = [
        "metric",
        "utility",
        "spearman",
        "sp_iv",
        "sp_iv_runs",
        "kendall",
        "kd_iv",
        "checkpoints",
        "runs",
        "conditions",
    ]
    col = {c: i for i, c in enumerate(out_cols)}
    assert len(sp) == len(out_cols)
    assert (
        sp[col["checkpoints"]] == 4 and sp[col["runs"]] == 2 and sp[col["conditions"]] == 3
    )  # 2 runs of 2 epochs, 3 held-out conditions
    assert np.isfinite(sp[col["spearman"]]) and np.isfinite(sp[col["kendall"]])
    assert list((tmp_path / "sweep").rglob("correlation/mse_vs_energy_benefit.png"))


def test_nested_resampling_counts_a_run_once_however_many_checkpoints_it_has(rng):
    """Three runs of six near-identical checkpoints each: over conditions alone the correlation
    looks certain; resampling runs (and checkpoints within them) shows three points are few."""
    from evaluation.report.bootstrap import percentile_interval
    from evaluation.report.correlation import run_resampled

    data, _ = _sweep(rng, n_ckpt=3, n_cond=30)
    rep = lambda a: np.repeat(a, 6, axis=0) * (1 + 1e-3 * rng.normal(size=(18, a.shape[1])))  # noqa: E731
    data = SweepData(
        [f"c{i}" for i in range(18)],
        {k: rep(v) for k, v in data.recon.items()},
        {},
        {k: rep(v) for k, v in data.gain.items()},
        {k: np.repeat(v, 6, 0) for k, v in data.cfd_gain.items()},
        rep(data.regret),
        [f"run{i // 6}" for i in range(18)],
    )
    naive = across_checkpoints(data, "mse", "energy_benefit", n_boot=300)
    data.recon["mse_x2"] = 2 * data.recon["mse"]
    draws = run_resampled(data, ["mse", "mse_x2"], "energy_benefit", n_boot=300)
    lo, hi = percentile_interval(draws[0])
    assert naive.value < -0.7 and (naive.high - naive.low) < 0.3
    assert (hi - lo) > 2 * (naive.high - naive.low)
    # paired: the same draws for both metrics, so a rescaled copy of a metric agrees on every draw
    ok = np.isfinite(draws).all(0)
    assert np.allclose(np.abs(draws[0][ok]), np.abs(draws[1][ok]))


def test_one_unit_gives_no_interval_not_an_error():
    from evaluation.report.bootstrap import bootstrap_interval, resample_distribution
    from evaluation.report.headline import fmt_interval

    assert resample_distribution(lambda idx: [1.0, 2.0], 1, 5).shape == (2, 5)
    lo, hi = bootstrap_interval(lambda idx: 3.0, 1, 10)
    assert np.isnan(lo) and np.isnan(hi)  # issue 40: was [3.0, 3.0], and [97.2, 97.2] beside 97.5
    assert fmt_interval(97.5, lo, hi, n_conditions=1) == "97.5 % [n/a: one condition]"
