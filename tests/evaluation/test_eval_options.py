"""EvalOptions: cfg.eval read once, and the inference settings and run settings it builds."""

import pytest

from surrogates.inference.settings import InferenceSettings
from evaluation.score.options import EvalOptions
from tests.hydra_utils import compose_cfg


def _options(*overrides):
    return EvalOptions.from_config(compose_cfg("evaluate", overrides=list(overrides)).eval)


def test_the_defaults_come_from_the_config_and_a_missing_key_is_named():
    o = _options()
    assert (o.n_starts, o.conditions, o.compare_max, o.examples) == (36, "test", 110, ((2.0, 5.0), (4.0, 45.0)))
    ev = dict(compose_cfg("evaluate").eval)
    del ev["bootstrap"]
    with pytest.raises(ValueError, match=r"eval.bootstrap: missing; expected the key of conf/evaluate.yaml"):
        EvalOptions.from_config(ev)


def test_counts_follow_one_whole_number_rule():
    assert _options("eval.n_starts=12.0").n_starts == 12
    for bad, match in (
        ("eval.n_starts=12.5", r"eval.n_starts=12.5: expected a whole number"),
        ("eval.n_jobs=true", r"eval.n_jobs=True: expected a whole number"),
        ("eval.n_starts=0", r"eval.n_starts=0: expected a whole number >= 1"),
        ("eval.compare_split=test", r"eval.compare_split: expected train or val"),
        ("eval.conditions=every", r"eval.conditions='every': expected one of"),
        ("eval.progress=maybe", r"eval.progress='maybe': expected true or false"),
        ("eval.speed_edges=[3,1]", r"eval.speed_edges=\[3, 1\]: expected two or more increasing"),
    ):
        with pytest.raises(ValueError, match=match):
            _options(bad)


def test_the_options_build_the_rows_inference_settings():
    o = _options("eval.impose_slices=true", "eval.symmetry=[z,y]", "eval.cpu_kernels=false")
    s = o.inference
    assert s == InferenceSettings("cpu", "32", True, ("y", "z"), False)
    assert s.as_record() == {
        "precision": "32",
        "impose_slices": True,
        "symmetry": ("y", "z"),
        "changes": ["each volume's axis planes set to its slice model's (eval.impose_slices)"],
    }


def test_run_settings_beside_a_checkpoint_are_read_and_bad_ones_named(tmp_path):
    import json

    from surrogates.checkpoints.run_settings import RunSettings, read_run_settings, write_run_settings

    ck = tmp_path / "m" / "model.ckpt"
    ck.parent.mkdir()
    ck.write_bytes(b"x")
    sl = tmp_path / "s" / "model.ckpt"
    sl.parent.mkdir()
    sl.write_bytes(b"y")
    assert read_run_settings(ck) is None
    path = write_run_settings(ck, RunSettings(str(sl), True, ("z",), "val"))
    assert json.loads(path.read_text())["slice_ckpt"] == "../s/model.ckpt"
    assert read_run_settings(ck) == RunSettings(str(sl.resolve()), True, ("z",), "val")
    for body, match in (
        ({"impose_slices": "yes"}, r"inference.json: field 'impose_slices' is 'yes'"),
        ({"symmetry": ["x"]}, r"field 'symmetry'=\['x'\]: unknown plane"),
        ({"slice_ckpt": "../none.ckpt"}, r"field 'slice_ckpt' names .*none.ckpt, which does not exist"),
        ({"slices": True}, r"field 'slices' unknown"),
    ):
        path.write_text(json.dumps(body))
        with pytest.raises((ValueError, FileNotFoundError), match=match):
            read_run_settings(ck)


def test_a_row_trained_on_another_source_is_said():
    from evaluation.score.conditions import Provenance
    from evaluation.score.plan import other_source

    p = Provenance("a.ckpt", "openfoam-v1912-simpleFoam-kOmegaSST", frozenset(), frozenset())
    (line,) = other_source({"m": [p]}, "openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers", "v2.h5")
    assert "row 'm' was trained on openfoam-v1912-simpleFoam-kOmegaSST; v2.h5 is" in line and "held out" in line
    assert other_source({"m": [p]}, p.source, "v1.h5") == []
