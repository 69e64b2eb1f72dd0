"""Benefit intervals: paired bootstrap over conditions and starts."""

import pytest

from evaluation.report.aggregate import Aggregate
from evaluation.report.headline import headline_interval_table, paired_difference_table
from tests.record_factory import make_record


def _records(rng, n_cond=40, K=12, shares=None):
    """Records whose rows recover known shares of a 10 J per-trajectory CFD saving."""
    shares = shares or {"good": 0.9, "half": 0.5}
    recs = []
    for c in range(n_cond):
        cur = rng.normal(100, 5, K)
        saving = rng.normal(10, 3, K)
        angle = float(5 + 10 * (c % 5))
        rows = {"current": ("baseline", cur), "cfd": ("baseline", cur - saving)}
        for name, s in shares.items():
            rows[name] = ("field", cur - s * saving + rng.normal(0, 1, K))
        for name, (kind, e) in rows.items():
            recs.append(make_record(name, c, 2.0, angle, e.tolist(), kind, high_velocity_cells=e.tolist()))
    return recs


def test_interval_contains_the_known_share_and_the_paired_sign_is_right(rng):
    agg = Aggregate(_records(rng, shares={"good": 0.9, "half": 0.5, "good_too": 0.9}))
    head = headline_interval_table(agg, "synthetic", n_boot=400)
    cell = dict((r[0], r[-1]) for r in head.rows)["good"]
    value, lo, hi = (float(x) for x in cell.replace("%", "").replace("[", "").replace("]", "").replace(",", "").split())
    assert lo < 90.0 < hi and lo < value < hi and hi - lo < 10
    pairs = {(r[0], r[1]): r for r in paired_difference_table(agg, "synthetic", n_boot=400).rows}
    g_h = pairs[("good", "half")]
    assert g_h[2] == pytest.approx(40, abs=5) and g_h[4] == "yes"
    lo, hi = (float(x) for x in g_h[3].strip("[]").split(","))
    assert 0 < lo < 40 < hi
    assert pairs[("good", "good_too")][4] == "no"  # equal shares: the interval spans 0


@pytest.mark.parametrize("with_ties", [False, True])
def test_batched_benefit_matches_one_resample_at_a_time(rng, with_ties):
    import numpy as np

    from evaluation.report.benefit import BenefitArrays, batched_benefit

    n, K, S = 30, 12, 4
    cur = rng.normal(100, 5, (n, K))
    saving = rng.normal(0.3, 3, (n, K))  # small and noisy: some resamples are undefined
    arr = BenefitArrays(
        cur=cur,
        cfd=cur - saving,
        sur=cur - 0.7 * saving + rng.normal(0, 1, (n, K)),
        ok=rng.random((n, K)) > 0.2,
        tie=(cur[:, None, :] + rng.normal(0, 2.0, (n, S, K))) if with_ties else None,
    )
    B = 200
    idx = rng.integers(0, n, (B, n))
    starts = rng.integers(0, K, (B, n, K))
    got = batched_benefit(arr, idx, starts)
    want = np.array([(lambda b: b.value if b.defined else np.nan)(arr.benefit(idx[i], starts[i])) for i in range(B)])
    assert np.isnan(want).any() and np.isfinite(want).any()  # both kinds of resample occur
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], rtol=1e-12)


def test_a_path_approximator_reads_as_energy_against_current_with_its_collision_share(rng):
    """A trajectory row 12 % above current on its collision-free starts, a quarter of its
    starts colliding at a far higher energy: the cell says +12 %, 25 % collide, never a benefit."""
    recs = _records(rng, n_cond=20, K=8, shares={"good": 0.9})
    for c in range(20):
        cur = next(r for r in recs if r.planner == "current" and r.index == c).energy_j
        e = 1.12 * cur
        hit = [k % 4 == 0 for k in range(8)]
        e = [1e6 if h else float(x) for h, x in zip(hit, e)]
        recs.append(
            make_record(
                "cfd_nn",
                c,
                2.0,
                float(5 + 10 * (c % 5)),
                e,
                "trajectory",
                collision=hit,
                planned_cost_j=[float("nan")] * 8,
            )
        )
    from evaluation.report.benefit import BenefitArrays, change_against_current

    agg = Aggregate(recs)
    assert change_against_current(
        BenefitArrays.of(agg, "cfd_nn", "energy_j", agg.bin_mask(None, None))
    ) == pytest.approx(0.12, abs=1e-9)
    head = headline_interval_table(agg, "synthetic", n_boot=200)
    names = [r[0] for r in head.rows]
    assert names.index("good") < names.index("cfd_nn") and any(
        n.startswith("— reference path approximators") for n in names
    )
    cell = dict((r[0], r[-1]) for r in head.rows)["cfd_nn"]
    assert cell.startswith("energy vs current +12.0 % [+12.0, +12.0]") and cell.endswith("; 25 % collide")
    good = dict((r[0], r[-1]) for r in head.rows)["good"]
    assert "energy vs current" not in good and good.endswith("]")
