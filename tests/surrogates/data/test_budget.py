"""Nested training tables for the budget curve: maximin spacing, nesting, the split's own held-out set."""

import json

import numpy as np
import pytest

from surrogates.data.budget import main, maximin_order, nested_splits


def _grid():
    return [(s, a) for s in np.arange(0.5, 5.01, 0.5) for a in range(0, 51, 5)]


def test_the_order_starts_at_the_centre_and_then_takes_the_corners():
    order = maximin_order(_grid())
    assert order[0] == (2.5, 25.0)  # nearest the centre (2.75 m/s, 25 deg), the lower speed on a tie
    corners = {(0.5, 0.0), (0.5, 50.0), (5.0, 0.0), (5.0, 50.0)}
    assert set(order[1:5]) == corners
    assert sorted(order) == sorted((float(s), float(a)) for s, a in _grid())  # each once


def test_every_prefix_is_spread_further_than_a_run_of_the_grid():
    pts = np.array(maximin_order(_grid())) / [0.5, 5.0]
    for n in (11, 22, 33):
        sub = pts[:n]
        gaps = [np.min(np.delete(np.linalg.norm(sub - p, axis=1), i)) for i, p in enumerate(sub)]
        # the smallest gap shrinks as N grows, but never below one grid step
        assert min(gaps) >= 1.0 - 1e-9, n
    fill = lambda sub: max(np.min(np.linalg.norm(sub - p, axis=1)) for p in pts)  # noqa: E731
    assert fill(pts[:11]) > fill(pts[:22]) > fill(pts[:33])  # the largest hole shrinks


def test_the_tables_are_nested_and_keep_the_held_out_conditions(tmp_path):
    grid = [list(p) for p in _grid()]
    split = {"train": grid[:66], "val": grid[66:88], "test": grid[88:]}
    tables = nested_splits(split, [33, 11, 22, 66])
    assert list(tables) == [11, 22, 33, 66]
    for small, big in ((11, 22), (22, 33), (33, 66)):
        assert tables[big]["train"][:small] == tables[small]["train"]
    assert all(t["test"] == split["test"] and t["val"] == split["val"] for t in tables.values())
    assert sorted(map(tuple, tables[66]["train"])) == sorted(map(tuple, split["train"]))
    with pytest.raises(ValueError, match="67 training conditions asked; the split has 66"):
        nested_splits(split, [67])
    f = tmp_path / "split_128.json"
    f.write_text(json.dumps(split))
    assert main([str(f), "--sizes", "11,22", "--out-dir", str(tmp_path / "b")]) == 0
    assert json.loads((tmp_path / "b" / "split_128_N11.json").read_text()) == tables[11]
