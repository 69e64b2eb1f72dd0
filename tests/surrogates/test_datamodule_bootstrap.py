"""Bagging: ``data.bootstrap`` resamples the training conditions, and only those."""

import numpy as np
import pytest

from surrogates.data.datamodule import WakeDataModule


@pytest.fixture(scope="module")
def small_file(tmp_path_factory):
    from surrogates.data.build import build_synthetic

    path = tmp_path_factory.mktemp("bag") / "s16.h5"
    build_synthetic(path, 16, speeds="1:4:1", angles="0:50:10")
    return path


def test_a_bootstrap_draws_training_conditions_with_replacement_and_leaves_the_rest(small_file):
    plain = WakeDataModule(str(small_file), 16, build_if_missing=False)
    bag = WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap=3)
    train = plain.training_indices()
    drawn = bag.training_indices()
    assert len(drawn) == len(train) and set(drawn) <= set(train)
    assert len(set(drawn)) < len(train)  # with replacement: some drawn twice, some left out
    assert np.array_equal(
        drawn, WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap=3).training_indices()
    )
    assert not np.array_equal(
        drawn, WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap=4).training_indices()
    )
    bag.setup()
    plain.setup()
    assert np.array_equal(bag.split.val, plain.split.val) and np.array_equal(bag.split.test, plain.split.test)
    # the record calls the whole training split seen: nothing it could have drawn is held out
    assert bag.conditions_record() == plain.conditions_record()
    assert len(bag.train_dataloader().dataset) == len(train)
    with pytest.raises(ValueError, match="data.bootstrap"):
        WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap="x").training_indices()


def test_balanced_headings_repeat_the_sparse_ones():
    import numpy as np

    from surrogates.data.datamodule import balanced_by_heading

    angle = np.array([0.0, 0.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
    idx = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10])
    out = balanced_by_heading(idx, angle)
    counts = {a: int((angle[out] == a).sum()) for a in (0.0, 10.0, 20.0)}
    assert counts == {0.0: 6, 10.0: 6, 20.0: 6}  # 2 x 3, 6 x 1, 3 x 2
    assert set(out) == set(idx)
    assert balanced_by_heading(np.array([], int), angle).size == 0


def test_the_datamodule_balances_its_training_draws(small_dataset):
    import numpy as np

    from surrogates.data.datamodule import WakeDataModule

    plain = WakeDataModule(path=str(small_dataset), resolution=32, build_if_missing=False, fractions=(0.5, 0.25, 0.25))
    bal = WakeDataModule(
        path=str(small_dataset),
        resolution=32,
        build_if_missing=False,
        fractions=(0.5, 0.25, 0.25),
        balance_headings=True,
    )
    a, b = plain.training_indices(), bal.training_indices()
    assert set(a) == set(b) and len(b) >= len(a)
    ang = np.asarray(bal.angle)
    per = [int((ang[b] == h).sum()) for h in np.unique(ang[a])]
    assert max(per) - min(per) <= max(per) // 2  # about equal draws per heading
