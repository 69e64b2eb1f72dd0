"""Hostile inputs to runs: bad evaluation options, interrupted and concurrent training runs, bad
prediction requests and output paths that cannot be written (the checkpoint and export cases are
in test_hostile.py)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from surrogates.checkpoints.loading import CheckpointError, read_checkpoint

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "override, named",
    [
        ("eval.n_starts=-1", "eval.n_starts"),
        ("eval.n_starts=0", "eval.n_starts"),
        ("eval.tie_break_samples=-1", "eval.tie_break_samples"),
        ("eval.n_jobs=0", "eval.n_jobs"),
    ],
)
def test_bad_eval_options_are_named_in_one_line(tmp_path, override, named):
    r = subprocess.run(
        [sys.executable, "evaluate.py", override, f"paths.root_dir={tmp_path}", "build_if_missing=false"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip().startswith("evaluate.py: error: " + named)


def test_resuming_from_another_kind_of_checkpoint_names_the_kind(tiny_checkpoints, small_dataset, tmp_path):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg(
        overrides=[
            "model=patchgan",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            f"paths.root_dir={tmp_path}",
            f"ckpt_path={tiny_checkpoints['slice2d']}",
            "~logger",
        ]
    )
    with pytest.raises(CheckpointError, match="slice model"):
        train(cfg)
    cfg = compose_cfg(
        overrides=[
            "model=patchgan",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            f"paths.root_dir={tmp_path}",
            f"ckpt_path={tiny_checkpoints['gan2d3d_sa']}",
            "~logger",
        ]
    )
    with pytest.raises(CheckpointError, match="model=gan2d3d_sa"):
        train(cfg)


@pytest.mark.parametrize(
    "speed, angle, resolution",
    [
        ([2.0, 3.0], 20.0, None),
        ("2.5", 20.0, None),
        (True, 20.0, None),
        (2.5, 20.0, 0),
        (2.5, 20.0, -4),
        (2.5, 20.0, 64.5),
    ],
)
def test_predict_refuses_what_is_not_one_condition(tiny_checkpoints, speed, angle, resolution):
    from surrogates.inference.pipeline import SurrogatePipeline

    pipe = SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)
    with pytest.raises(ValueError, match="expected"):
        pipe.predict(speed, angle, resolution)


def test_vtk_into_a_folder_that_is_a_file_is_one_line(tiny_dataset, tmp_path):
    pytest.importorskip("vtk")
    (tmp_path / "blocked").write_text("a file")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "surrogates.data",
            "vtk",
            str(tiny_dataset),
            "--index",
            "0",
            "--out",
            str(tmp_path / "blocked" / "c.vti"),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert str(tmp_path / "blocked") in r.stderr


def test_run_folders_are_unique_for_runs_started_together(tmp_path):
    from omegaconf import OmegaConf

    code = "import surrogates; from omegaconf import OmegaConf; print(OmegaConf.create({'d': '${run_id:}'}).d)"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code],
            cwd=REPO,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "SLURM_JOB_ID": ""},
        )
        for _ in range(4)
    ]
    names = [p.communicate()[0].strip() for p in procs]
    assert len(set(names)) == 4, names
    cfg = OmegaConf.create({"a": "${run_id:}", "b": "${run_id:}"})
    assert cfg.a == cfg.b  # one value per config: hydra.run.dir and paths.output_dir agree
    env = {**os.environ, "SLURM_JOB_ID": "4242", "SLURM_ARRAY_JOB_ID": "4240", "SLURM_ARRAY_TASK_ID": "2"}
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, env=env).stdout.strip()
    assert out == "slurm-4240_2"  # a requeued array task finds its own folder again


def test_sigterm_mid_epoch_saves_and_resumes_to_the_same_step_count(small_dataset, tmp_path):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    def cfg(root, *extra):
        return compose_cfg(
            overrides=[
                "model=patchgan",
                "data.resolution=32",
                f"data.path={small_dataset}",
                "data.build_if_missing=false",
                "data.batch_size=2",
                f"paths.root_dir={root}",
                "trainer.max_epochs=2",
                "trainer.limit_train_batches=4",
                "trainer.limit_val_batches=1",
                "~logger",
                *extra,
            ]
        )

    _, whole = train(cfg(tmp_path / "whole"))
    full_steps, full_batches = whole["trainer"].global_step, whole["model"].batches_seen
    assert (full_steps, full_batches) == (16, 8)  # 2 epochs x 4 batches, G and D steps

    killed = cfg(
        tmp_path / "killed",
        "+callbacks.kill._target_=tests.test_hostile.SigtermAt",
        "+callbacks.kill.epoch=0",
        "+callbacks.kill.batch=2",
    )
    with pytest.raises(SystemExit) as stop:
        train(killed)
    assert stop.value.code == 143  # not 0: a preempted run is not a finished one
    last = next((tmp_path / "killed").glob("outputs/train/patchgan/*/checkpoints/last.ckpt"))
    ck = read_checkpoint(last)
    assert ck["global_step"] == 6 and ck["batches_seen"] == 3  # mid-epoch: 3 of 4 batches done

    _, resumed = train(cfg(tmp_path / "resumed", f"ckpt_path={last}"))
    assert (resumed["trainer"].global_step, resumed["model"].batches_seen) == (full_steps, full_batches)
    # ckpt_path=last finds the killed run's last.ckpt from a new run folder (outside SLURM)
    _, again = train(cfg(tmp_path / "killed", "ckpt_path=last", "trainer.max_epochs=1"))
    assert again["trainer"].global_step >= 6
    with pytest.raises(ValueError, match="ckpt_path=last: no earlier run of model=patchgan"):
        train(cfg(tmp_path / "nothing", "ckpt_path=last"))
    from surrogates.checkpoints.loading import CheckpointError

    with pytest.raises(CheckpointError, match=r"tensors have other shapes .* \(first: "):
        train(cfg(tmp_path / "other", f"ckpt_path={last}", "model.generator.base_channels=8"))


def test_two_training_runs_started_together_get_two_folders(small_dataset, tmp_path):
    args = [
        sys.executable,
        "train.py",
        "model=slice2d",
        "data.resolution=32",
        f"data.path={small_dataset}",
        "data.build_if_missing=false",
        f"paths.root_dir={tmp_path}",
        "train=false",
        "~logger",
    ]
    procs = [
        subprocess.Popen(args, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    errs = [p.communicate()[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    assert len(list((tmp_path / "outputs" / "train" / "slice2d").iterdir())) == 2


def test_eval_device_is_checked_before_anything_runs():
    import torch

    from evaluation.score.selection import resolve_device

    assert resolve_device("cpu") == "cpu"
    assert resolve_device("auto") == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="eval.device='tpu'"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            resolve_device("cuda")


def test_timed_checkpoints_and_epoch_ends_share_one_last_ckpt(small_dataset, tmp_path):
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    cfg = compose_cfg(
        overrides=[
            "model=slice2d",
            "data.resolution=32",
            f"data.path={small_dataset}",
            "data.build_if_missing=false",
            "data.batch_size=2",
            f"paths.root_dir={tmp_path}",
            "trainer.max_epochs=2",
            "trainer.limit_train_batches=3",
            "trainer.limit_val_batches=1",
            "~logger",
            "callbacks.preemption_checkpoint.every_minutes=1e-6",
            "+callbacks.preemption_checkpoint.check_every_n_batches=1",
        ]
    )
    _, objs = train(cfg)
    folder = next(tmp_path.glob("outputs/train/slice2d/*/checkpoints"))
    assert not list(folder.glob("last-v*.ckpt")), sorted(p.name for p in folder.iterdir())
    assert read_checkpoint(folder / "last.ckpt")["global_step"] == objs["trainer"].global_step == 12
