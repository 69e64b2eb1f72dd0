import numpy as np
import pytest

from evaluation.score.conditions import Provenance, combined_split, condition_splits, select_split
from surrogates.data.datamodule import conditions_record, datamodule_split


def _prov(train, val, source="synthetic-wake-v3"):
    return Provenance("x.ckpt", source, frozenset(train), frozenset(val))


def test_condition_identity_is_source_speed_angle():
    p = _prov({(1.0, 0.0)}, {(2.0, 0.0)})
    assert p.split("synthetic-wake-v3", 1.0, 0.0) == "train"
    assert p.split("synthetic-wake-v3", 2.0, 0.0) == "val"
    assert p.split("synthetic-wake-v3", 3.0, 0.0) == "test"
    assert p.split("wakeset-csv", 1.0, 0.0) == "unseen"  # another source: never seen, even at the same (U, theta)
    q = _prov({(3.0, 0.0)}, set())
    assert combined_split([p, q], "synthetic-wake-v3", 3.0, 0.0) == "train"  # trained on by any: train
    assert combined_split([], "synthetic-wake-v3", 3.0, 0.0) == "test"


def test_held_out_selection_follows_each_checkpoints_own_record():
    speed = np.repeat(np.arange(1.0, 5.0), 3)
    angle = np.tile([0.0, 25.0, 50.0], 4)
    # a checkpoint trained with an angle hold-out, another seed, and max_conditions
    split = datamodule_split(
        speed, angle, {"fractions": [0.8, 0.1, 0.1], "seed": 7, "holdout_angle": [45, 50], "max_conditions": None}
    )
    rec = conditions_record("synthetic-wake-v3", 64, speed, angle, split)
    p = Provenance("a.ckpt", rec["source"], frozenset(map(tuple, rec["train"])), frozenset(map(tuple, rec["val"])))
    labels = condition_splits([p], "synthetic-wake-v3", speed, angle)
    held = select_split(labels, "test")
    assert set(angle[held]) == {50.0}  # exactly the held-out range, whatever eval's own seed
    assert (labels[angle < 45] != "test").all()
    assert select_split(labels, "all").all() and (select_split(labels, "train") == (labels == "train")).all()
    with pytest.raises(ValueError, match="eval.conditions"):
        select_split(labels, "everything")


def test_evaluate_refuses_when_no_condition_is_held_out(small_dataset, tiny_checkpoints, tmp_path):
    from evaluation.run import evaluate
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg(
        "evaluate",
        overrides=[
            "resolution=32",
            f"dataset={small_dataset}",
            f"eval.run_dir={tmp_path}",
            "eval.n_jobs=1",
            "eval.progress=false",
            f"slice_ckpt={tiny_checkpoints['slice2d']}",
            f"ckpt=[{tiny_checkpoints['patchgan']}]",
            "fid_encoder=null",
            "path_nn.current_nn=null",
            "path_nn.cfd_nn=null",
            "eval.speeds='1:2:1'",
            "eval.angles='0:0:1'",
        ],
    )
    with pytest.raises(
        ValueError, match=r"eval.conditions=test: none of the 2 selected conditions .* qualifies .*train"
    ):
        evaluate(cfg)


def test_a_row_mixing_data_sources_is_named():
    from evaluation.score.conditions import mixed_sources

    rans = Provenance("volume.ckpt", "openfoam-v1912", frozenset(), frozenset())
    synth = Provenance("slice.ckpt", "synthetic-wake-v3", frozenset(), frozenset())
    synth_3d = Provenance("patchgan.ckpt", "synthetic-wake-v3", frozenset(), frozenset())
    lines = mixed_sources({"grown_rans": [synth, rans], "patchgan": [synth, synth_3d]})
    assert len(lines) == 1
    assert (
        "grown_rans" in lines[0]
        and "slice.ckpt on synthetic-wake-v3" in lines[0]
        and "volume.ckpt on openfoam-v1912" in lines[0]
    )
