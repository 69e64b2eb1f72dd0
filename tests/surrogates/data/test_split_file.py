"""A recorded condition split: read back exactly, refused with the file's name when it does not
cover the dataset, and used by the data module in place of fractions and seed."""

import json

import numpy as np
import pytest

from surrogates.data.datamodule import WakeDataModule, split_conditions
from surrogates.data.split_file import read_split_file, split_record

SPEED = np.array([1.0, 1.0, 2.0, 2.0, 3.0, 3.0], np.float32)
ANGLE = np.array([0.0, 30.0, 0.0, 30.0, 0.0, 30.0], np.float32)


def _write(tmp_path, rec):
    p = tmp_path / "split.json"
    p.write_text(json.dumps(rec))
    return p


def test_a_written_split_reads_back_the_same_indices(tmp_path):
    split = split_conditions(SPEED, ANGLE, (0.5, 0.25, 0.25), seed=3)
    got = read_split_file(_write(tmp_path, split_record(SPEED, ANGLE, split)), SPEED, ANGLE)
    for i, name in enumerate(("train", "val", "test")):
        assert np.array_equal(got[i], getattr(split, name))


def test_a_grown_dataset_keeps_the_old_labels(tmp_path):
    old = {"train": [[1, 0], [2, 0]], "val": [[1, 30]], "test": [[2, 30]]}
    grown = {k: v + ([[3, 0]] if k == "train" else [[3, 30]] if k == "test" else []) for k, v in old.items()}
    train, val, test = read_split_file(_write(tmp_path, grown), SPEED, ANGLE)
    assert train.tolist() == [0, 2, 4] and val.tolist() == [1] and test.tolist() == [3, 5]


@pytest.mark.parametrize(
    "rec, match",
    [
        (
            {"train": [[1, 0], [2, 0], [3, 0]], "test": [[1, 30], [2, 30]]},
            r"1 of the dataset's conditions are in no split \(\(3, 30\)\)",
        ),
        (
            {"train": [[1, 0], [2, 0], [3, 0], [9, 0]], "test": [[1, 30], [2, 30], [3, 30]]},
            r"lists 1 conditions the dataset lacks \(first: U=9 m/s",
        ),
        (
            {"train": [[1, 0], [2, 0], [3, 0], [1, 30]], "test": [[1, 30], [2, 30], [3, 30]]},
            r"\(U=1 m/s, 30 deg\) listed under both train and test",
        ),
        ({"training": [[1, 0]]}, r"expected the keys \['train', 'val', 'test'\]"),
        ({"train": [[1, 0, 5]]}, r"train: expected \[speed m/s, angle deg\] pairs"),
    ],
)
def test_a_split_file_that_does_not_cover_the_dataset_is_refused_by_name(tmp_path, rec, match):
    p = _write(tmp_path, rec)
    with pytest.raises(ValueError, match=match) as err:
        read_split_file(p, SPEED, ANGLE)
    assert str(p) in str(err.value)


def test_the_data_module_trains_on_the_recorded_split(small_dataset, tmp_path):
    from surrogates.data import load_dataset

    with load_dataset(small_dataset) as ds:
        sp, an = ds.speed, ds.angle
    rec = {
        "train": [[float(s), float(a)] for s, a in zip(sp[:8], an[:8])],
        "val": [[float(sp[8]), float(an[8])]],
        "test": [[float(s), float(a)] for s, a in zip(sp[9:], an[9:])],
    }
    dm = WakeDataModule(
        path=str(small_dataset), resolution=32, build_if_missing=False, split_file=str(_write(tmp_path, rec))
    )
    got = dm.conditions_record()
    assert got["train"] == [[round(float(s), 4), round(float(a), 4)] for s, a in zip(sp[:8], an[:8])]
    assert len(got["val"]) == 1 and len(got["test"]) == 3
