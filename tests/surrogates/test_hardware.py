"""bf16 only where the CPU runs it natively: elsewhere training and prediction fall back to fp32."""

import logging

import pytest

from surrogates import hardware


@pytest.fixture
def no_native_bf16(monkeypatch):
    monkeypatch.setattr(hardware, "cpu_has_native_bf16", lambda: False)


def test_bf16_on_a_cpu_without_native_bf16_trains_in_fp32(no_native_bf16):
    p, warning = hardware.training_precision("bf16-mixed", "cpu")
    assert p == "32-true" and "no native bf16" in warning and "allow_slow_bf16=true" in warning
    assert hardware.training_precision("bf16-mixed", "cpu", allow_slow_bf16=True) == ("bf16-mixed", None)
    assert hardware.training_precision("32-true", "cpu") == ("32-true", None)
    assert hardware.training_precision("bf16-mixed", "gpu") == ("bf16-mixed", None)  # a GPU's own bf16
    assert hardware.eval_precision("bf16-mixed", "cpu")[0] == "32"
    assert hardware.eval_precision("bf16-mixed", "cuda") == ("bf16-mixed", None)


def test_bf16_is_kept_where_the_cpu_has_it(monkeypatch):
    monkeypatch.setattr(hardware, "cpu_has_native_bf16", lambda: True)
    assert hardware.training_precision("bf16-mixed", "cpu") == ("bf16-mixed", None)
    assert hardware.eval_precision("bf16-mixed", "cpu") == ("bf16-mixed", None)


def test_train_records_the_precision_it_ran_in(no_native_bf16, small_dataset, tmp_path, caplog):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg(
        overrides=[
            "model=patchgan",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            f"paths.root_dir={tmp_path}",
            "trainer.precision=bf16-mixed",
            "train=false",
            "~logger",
        ]
    )
    with caplog.at_level(logging.WARNING):
        _, objects = train(cfg)
    assert objects["model"].run_config["trainer"]["precision"] == "32-true"
    assert str(objects["trainer"].precision) == "32-true"
    assert any("no native bf16" in r.getMessage() for r in caplog.records)
