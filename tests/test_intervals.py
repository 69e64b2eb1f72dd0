"""Benefit intervals: paired bootstrap over conditions and starts."""

import pytest

from evaluation.aggregate import Aggregate
from evaluation.headline import headline_interval_table, paired_difference_table


def _records(rng, n_cond=40, K=12, shares=None):
    """Records whose rows recover known shares of a 10 J per-trajectory CFD saving."""
    shares = shares or {"good": 0.9, "half": 0.5}
    recs = []
    for c in range(n_cond):
        cur = rng.normal(100, 5, K)
        saving = rng.normal(10, 3, K)
        base = {"index": c, "speed": 2.0, "angle": float(5 + 10 * (c % 5)), "starts": [[0, 0, k] for k in range(K)]}
        rows = {"current": ("baseline", cur), "cfd": ("baseline", cur - saving)}
        for name, s in shares.items():
            rows[name] = ("field", cur - s * saving + rng.normal(0, 1, K))
        for name, (kind, e) in rows.items():
            recs.append({**base, "planner": name, "kind": kind, "energy_j": e.tolist(), "high_velocity_cells": e.tolist(), "collision": [False] * K})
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
