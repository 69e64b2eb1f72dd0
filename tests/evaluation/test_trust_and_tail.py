"""The trust column and the regret tail (CVaR): cases whose answer is known."""

import numpy as np
import pytest

from evaluation.report.aggregate import Aggregate
from evaluation.report.conformal import ConformalScale
from evaluation.report.headline import headline_interval_table
from evaluation.report.regret_tail import cvar, regret_tail_table, tail_statistics
from evaluation.report.trust import calibrated_trust, condition_trust, trust_table
from tests.record_factory import make_record

K = 6


def _condition(c, cur, true, members, angle=5.0):
    """current, cfd (5 % below current) and an ensemble row 'ens' with its members' energies."""
    cur = np.full(K, float(cur))
    return [
        make_record("current", c, 2.0, angle, cur.tolist(), "baseline"),
        make_record("cfd", c, 2.0, angle, (0.95 * cur).tolist(), "baseline"),
        make_record(
            "ens",
            c,
            2.0,
            angle,
            np.full(K, float(true)).tolist(),
            "field",
            member_energy_j=[np.full(K, float(m)).tolist() for m in members],
            n_members=len(members),
        ),
    ]


def test_trusted_only_where_the_calibrated_upper_bound_clears_current():
    scale = ConformalScale(0.9, 2.0, 100)
    # members 96/98 -> centre 97, std 1.41, upper 97 + 2 x 1.41 = 99.8 < 100: trusted, and right (true 97)
    # members 90/104 -> centre 97, std 9.9, upper 116.8 > 100: not trusted though it beats current
    # members 95/97 but the truth is 103: trusted and wrong
    members = np.array([[[96.0] * K, [98.0] * K], [[90.0] * K, [104.0] * K], [[95.0] * K, [97.0] * K]])
    true = np.array([[97.0] * K, [97.0] * K, [103.0] * K])
    tr = condition_trust(members, true, np.full((3, K), 100.0), scale)
    assert tr.trusted.tolist() == [True, False, True]
    assert tr.beats_current.tolist() == [True, True, False]
    assert tr.summary() == "2/3 trusted, 1 right"


def test_calibration_reads_only_the_calibration_conditions_and_the_headline_shows_the_column():
    # calibration: members 96/100 (centre 98, std 2.83), the truth exactly 1 std above: q = 1
    std = np.std([96.0, 100.0], ddof=1)
    cal = Aggregate([r for c in range(20) for r in _condition(c, 100, 98.0 + std, [96.0, 100.0])])

    def held(truth_b):
        # A: members 96/97, upper 96.5 + 0.71 < 100: trusted. B: members 98.5/100.5, upper 99.5 + 1.41 > 100: not
        return Aggregate(_condition(100, 100, 97, [96.0, 97.0]) + _condition(101, 100, truth_b, [98.5, 100.5]))

    trust = calibrated_trust(cal, held(99.0))
    assert set(trust) == {"ens"} and trust["ens"].trusted.tolist() == [True, False]
    # the held-out truth far off changes the verdict column only, never q (fitted on calibration)
    assert calibrated_trust(cal, held(150.0))["ens"].trusted.tolist() == [True, False]
    head = headline_interval_table(held(99.0), "held-out", n_boot=50, trust=trust)
    assert (
        head.columns[-1].startswith("trust") and dict((r[0], r[-1]) for r in head.rows)["ens"] == "1/2 trusted, 1 right"
    )
    t = trust_table(held(99.0), trust)
    assert t.rows[0][0] == "ens" and t.rows[0][-2] == pytest.approx(100.0) and t.rows[0][-1] == pytest.approx(100.0)


def test_cvar_is_the_mean_of_the_worst_tenth():
    v = np.arange(100, dtype=float)  # 0..99: 90th percentile 89.1, worst tenth 90..99
    assert cvar(v, 0.9) == pytest.approx(94.5)
    regret = np.array([[0.0, 1.0, 2.0, 50.0]])
    ok = np.array([[True, True, True, False]])  # a colliding trajectory is left out
    mean, var, cv = tail_statistics(regret, ok, 0.9)
    assert mean == pytest.approx(1.0) and cv == pytest.approx(2.0) and var == pytest.approx(1.8)


def test_the_regret_tail_table_has_a_row_per_bin_and_a_cvar_at_least_the_mean():
    rng = np.random.default_rng(0)
    recs = []
    for c in range(12):
        cur = rng.normal(100, 3, K)
        cfd = 0.9 * cur
        recs += [
            make_record("current", c, 2.0, 5.0 + 20 * (c % 3), cur.tolist(), "baseline"),
            make_record("cfd", c, 2.0, 5.0 + 20 * (c % 3), cfd.tolist(), "baseline"),
            make_record("row", c, 2.0, 5.0 + 20 * (c % 3), (cfd * (1 + rng.exponential(0.02, K))).tolist(), "field"),
        ]
    t = regret_tail_table(Aggregate(recs), "held-out", n_boot=100)
    rows = {r[1]: r for r in t.rows}
    assert "all angles" in rows and len(t.rows) == 4
    for r in t.rows:
        assert 0 <= r[4] <= r[6] and r[5] <= r[6]
