"""Distributed training through train.py: 2 CPU processes (gloo) for each 3D model."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.parametrize("model", ["patchgan", "gan2d3d_sa"])
def test_train_ddp_two_cpu_processes(small_dataset, tmp_path, model):
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        f"model={model}",
        "experiment=smoke",
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.devices=2",
        "trainer.precision=32-true",
        "trainer.limit_train_batches=2",
        f"data.path={small_dataset}",
        "data.build_if_missing=false",
        f"paths.root_dir={tmp_path}",
        "~callbacks.progress_bar",
        "trainer.enable_progress_bar=false",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    log = out.stdout + out.stderr
    assert out.returncode == 0, log[-3000:]
    for rank in (0, 1):
        assert f"[rank {rank}] finished training {model} (2 ranks)" in log, log[-3000:]
    assert log.count(f"training {model} at 32^3") == 1, log[-3000:]  # said once, by rank zero
    ckpts = list((tmp_path / "outputs" / "train" / model).glob("*/checkpoints/last.ckpt"))
    assert len(ckpts) == 1, ckpts
    pngs = list((tmp_path / "outputs" / "train" / model).rglob("val_slices/*.png"))
    assert len(pngs) == 1  # rank zero only
    print(
        f"{model}: "
        + " | ".join(line for line in log.splitlines() if "finished training" in line or "GLOBAL_RANK" in line)
    )
