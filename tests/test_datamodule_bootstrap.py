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
    assert np.array_equal(drawn, WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap=3).training_indices())
    assert not np.array_equal(drawn, WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap=4).training_indices())
    bag.setup()
    plain.setup()
    assert np.array_equal(bag.split.val, plain.split.val) and np.array_equal(bag.split.test, plain.split.test)
    # the record calls the whole training split seen: nothing it could have drawn is held out
    assert bag.conditions_record() == plain.conditions_record()
    assert len(bag.train_dataloader().dataset) == len(train)
    with pytest.raises(ValueError, match="data.bootstrap"):
        WakeDataModule(str(small_file), 16, build_if_missing=False, bootstrap="x").training_indices()
