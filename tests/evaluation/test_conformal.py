"""Split conformal calibration of an ensemble's spread: coverage on exchangeable data, the
conditional check, and a calibration that reads the validation conditions only."""

import numpy as np
import pytest

from evaluation.report.aggregate import Aggregate
from evaluation.report.conformal import (
    centre_and_scale,
    covered,
    fit_scale,
    normalised_residuals,
    spread_quartile_coverage,
)
from evaluation.report.uncertainty import calibrated_coverage_table
from tests.record_factory import make_record


def _exchangeable(rng, n, M=4):
    """Members around a centre; the truth off the centre by heavy-tailed noise times a spread
    that varies by trajectory (so the spread carries information)."""
    centre = rng.uniform(80, 120, n)
    sd = rng.uniform(0.5, 5.0, n)
    members = centre[:, None] + sd[:, None] * rng.standard_normal((n, M))
    truth = centre + 2.0 * sd * rng.standard_t(3, n)
    return members.T[None], truth[None]  # (1, M, n), (1, n)


def test_coverage_on_exchangeable_data_is_the_target_within_sampling_error(rng):
    hits = []
    for _ in range(40):
        cal_m, cal_t = _exchangeable(rng, 500)
        test_m, test_t = _exchangeable(rng, 2000)
        c, s = centre_and_scale(cal_m)
        q = fit_scale(normalised_residuals(c, s, cal_t), 0.9)
        tc, ts = centre_and_scale(test_m)
        hits.append(covered(q, tc, ts, test_t).mean())
    hits = np.array(hits)
    # marginal guarantee: E[coverage] >= 0.9, and at most 0.9 + 1/(n+1) above it
    assert 0.895 <= hits.mean() <= 0.9 + 1 / 501 + 0.005
    assert hits.min() > 0.85 and hits.max() < 0.95


def test_too_few_calibration_points_give_an_infinite_interval():
    q = fit_scale(np.array([0.1, 0.2, 0.3]), 0.9)  # ceil(4 x 0.9) = 4 > 3
    assert q.quantile == np.inf and q.n_calibration == 3
    with pytest.raises(ValueError, match="expected a coverage in"):
        fit_scale(np.ones(10), 1.0)
    with pytest.raises(ValueError, match="at least 2 members"):
        centre_and_scale(np.ones((1, 5)))


def test_quartile_coverage_sees_where_the_spread_fails():
    spread = np.arange(100.0)
    hit = spread >= 50  # covered only where the spread is wide
    assert spread_quartile_coverage(hit, spread) == (0.0, 100.0)


def _aggregate(rng, n_cond, shift=0.0):
    recs = []
    for c in range(n_cond):
        angle = float(5 + 10 * (c % 5))
        members, truth = _exchangeable(rng, 6)
        truth = truth[0] + shift
        base = truth.min() - 5.0
        recs += [
            make_record("current", c, 2.0, angle, (truth + 10).tolist(), "baseline"),
            make_record("cfd", c, 2.0, angle, [base] * 6, "baseline"),
            make_record(
                "ens.expected_energy", c, 2.0, angle, truth.tolist(), member_energy_j=members[0].tolist(), n_members=4
            ),
        ]
    return Aggregate(recs)


def test_the_calibration_reads_the_validation_conditions_only(rng):
    val = _aggregate(np.random.default_rng(1), 60)
    held = _aggregate(np.random.default_rng(2), 40)
    far = _aggregate(np.random.default_rng(2), 40, shift=1e4)  # held-out truths moved far away
    a = calibrated_coverage_table(val, held, n_boot=50)
    b = calibrated_coverage_table(val, far, n_boot=50)
    assert a.rows[0][1] == b.rows[0][1] and a.rows[0][2] == 60 * 6  # the same q, from the 360 val trajectories
    assert a.rows[0][-3].startswith(("8", "9", "100")) and b.rows[0][-3].startswith("0.0 %")
    assert len(a.columns) == 3 + 4 + 3 and "deg" in a.columns[3]
    assert (
        calibrated_coverage_table(
            val, Aggregate([r for rs in held.by.values() for r in rs.values() if r.planner != "ens.expected_energy"])
        )
        is None
    )


def _binned(rng, n_cond, starts=40):
    """Conditions at 5-45 deg whose truth strays 4x further (per unit of spread) below 15 deg."""
    recs = []
    for c in range(n_cond):
        angle = float(5 + 10 * (c % 5))
        centre = rng.uniform(80, 120, starts)
        sd = rng.uniform(0.5, 5.0, starts)
        members = centre[None] + sd[None] * rng.standard_normal((4, starts))
        truth = centre + (8.0 if angle < 15 else 2.0) * sd * rng.standard_normal(starts)
        recs += [
            make_record("current", c, 2.0, angle, (truth + 10).tolist(), "baseline"),
            make_record("cfd", c, 2.0, angle, [truth.min() - 5.0] * starts, "baseline"),
            make_record(
                "ens.expected_energy", c, 2.0, angle, truth.tolist(), member_energy_j=members.tolist(), n_members=4
            ),
        ]
    return Aggregate(recs)


def test_a_q_per_angle_bin_holds_coverage_in_each_bin(rng):
    val, held = _binned(np.random.default_rng(3), 100), _binned(np.random.default_rng(4), 100)
    t = calibrated_coverage_table(val, held, n_boot=50)
    pooled, mondrian = t.rows
    assert mondrian[0] == "ens.expected_energy (q per angle bin)" and mondrian[1].count(" / ") == 3
    pct = lambda cell: float(cell.split(" %")[0])  # noqa: E731
    first_bin = [pct(pooled[3]), pct(mondrian[3])]
    assert first_bin[0] < 80 and 86 < first_bin[1] < 94  # one pooled q fails the wide bin; its own q does not
    assert all(86 < pct(c) < 94 for c in mondrian[3:5])


def test_the_spread_regret_table_ranks_by_range_and_by_deviation():
    """Five members 100 + (-e, -m, 0, m, e) J with the outer pair e closing in and the inner pair
    m opening out as the condition's regret grows: the 90 % range (driven by the outer pair)
    shrinks, the standard deviation (all members) grows, and the table ranks the regret by each."""
    from evaluation.report.uncertainty import spread_and_regret, uncertainty_table

    recs, K = [], 6
    t = np.linspace(0.4, 1.0, 12)
    for c, (e, m) in enumerate(zip(10 - 2.5 * t, 7.5 * t)):
        members = [np.full(K, 100 + x).tolist() for x in (-e, -m, 0.0, m, e)]
        truth = np.full(K, 100 + 0.5 * c)
        recs += [
            make_record("current", c, 2.0, 10.0, (truth + 10).tolist(), "baseline"),
            make_record("cfd", c, 2.0, 10.0, [100.0] * K, "baseline"),
            make_record("ens.expected_energy", c, 2.0, 10.0, truth.tolist(), member_energy_j=members, n_members=5),
        ]
    agg = Aggregate(recs)
    d = spread_and_regret(agg, "ens.expected_energy")
    np.testing.assert_allclose(
        d["scale"][:, 0], np.sqrt(((10 - 2.5 * t) ** 2 + (7.5 * t) ** 2) / 2)
    )  # % of a 100 J mean
    np.testing.assert_allclose(d["spread"][:, 0], 16 - t)
    row = uncertainty_table(agg, "held-out", n_boot=50).rows[0]
    assert row[4] == pytest.approx(-1.0) and row[6] == pytest.approx(1.0)
    # per angle bin: all 12 conditions sit in 0-15 deg, the other bins have none
    from evaluation.report.uncertainty import uncertainty_bin_table

    bins = uncertainty_bin_table(agg, "held-out", n_boot=50)
    assert bins.columns[2] == "0-15 deg (12 cond.)" and [r[1] for r in bins.rows] == [
        "90 % range",
        "standard deviation",
    ]
    assert bins.rows[0][2].startswith("-1.00") and bins.rows[1][2].startswith("+1.00") and bins.rows[0][3] == "n/a"
