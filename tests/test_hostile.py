"""Hostile inputs: checkpoints that try to run code, exports that fail half-way, bad options.

Each test here failed on c157e0c (see the issue's numbered cases)."""

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from surrogates.checkpoints import CheckpointError, export_checkpoint, load_module, main as ckpt_main, read_checkpoint

REPO = Path(__file__).resolve().parents[1]


def _planted(ckpt: dict, where: tuple, payload) -> dict:
    bad = copy.deepcopy(ckpt)
    node = bad["hyper_parameters"]
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = payload
    return bad


PLANTS = [
    ("generator", "resolution"),  # one level under an allowed target
    ("discriminator", "base_channels"),
    ("optimizer_g", "betas", 1),  # inside a list
    ("loss", "vgg_weights"),  # a branch no target names: still refused
]


@pytest.mark.parametrize("where", PLANTS, ids=lambda w: ".".join(map(str, w)))
def test_nested_target_anywhere_is_refused_before_it_runs(tiny_checkpoints, tmp_path, where):
    ckpt = read_checkpoint(tiny_checkpoints["patchgan"])
    pwned = tmp_path / "pwned.txt"
    payload = {"_target_": "pathlib.Path.touch", "_args_": [str(pwned)]}
    deep = {"a": [{"b": payload}]}  # and one buried further down inside a list
    for value in (payload, deep):
        bad = tmp_path / "bad.ckpt"
        torch.save(_planted(ckpt, where, value), bad)
        with pytest.raises(CheckpointError, match="pathlib.Path.touch"):
            load_module(bad)
        assert ckpt_main(["export", str(bad), "--to", str(tmp_path / "ship" / "model.ckpt")]) == 2
        assert not pwned.exists()
        assert not (tmp_path / "ship").exists()


def test_interpolation_that_would_build_a_target_is_refused(tiny_checkpoints, tmp_path):
    ckpt = read_checkpoint(tiny_checkpoints["patchgan"])
    bad = tmp_path / "bad.ckpt"
    torch.save(_planted(ckpt, ("generator", "resolution"), "${oc.decode:'{_target_: os.getcwd}'}"), bad)
    with pytest.raises(CheckpointError, match="interpolation"):
        load_module(bad)


def test_a_failed_export_keeps_the_shipped_pair(tiny_checkpoints, tmp_path):
    dst = tmp_path / "ship" / "model.ckpt"
    export_checkpoint(tiny_checkpoints["patchgan"], dst)
    card = dst.with_name("MODEL_CARD.md")
    before = (dst.read_bytes(), card.read_text())
    bad = tmp_path / "bad.ckpt"
    torch.save(
        _planted(read_checkpoint(tiny_checkpoints["patchgan"]), ("generator", "resolution"), {"_target_": "os.getcwd"}),
        bad,
    )
    assert ckpt_main(["export", str(bad), "--to", str(dst), "--force"]) == 2
    assert (dst.read_bytes(), card.read_text()) == before
    assert sorted(p.name for p in dst.parent.iterdir()) == ["MODEL_CARD.md", "model.ckpt"]  # no temporaries


def test_card_rename_failing_puts_the_old_weights_back(tiny_checkpoints, tmp_path, monkeypatch):
    dst = tmp_path / "ship" / "model.ckpt"
    export_checkpoint(tiny_checkpoints["patchgan"], dst)
    before = dst.read_bytes()
    real_replace = os.replace

    def replace(a, b):
        if str(b).endswith("MODEL_CARD.md"):
            raise OSError(28, "No space left on device")
        return real_replace(a, b)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OSError, match="No space"):
        export_checkpoint(tiny_checkpoints["gan2d3d_sa"], dst, force=True)
    monkeypatch.undo()
    assert dst.read_bytes() == before
    assert read_checkpoint(dst)["hyper_parameters"]["name"] == "patchgan"


def test_export_needs_force_and_each_file_has_its_own_card(tiny_checkpoints, tmp_path, capsys):
    dst = tmp_path / "ship" / "model.ckpt"
    assert ckpt_main(["export", str(tiny_checkpoints["patchgan"]), "--to", str(dst)]) == 0
    assert ckpt_main(["export", str(tiny_checkpoints["patchgan"]), "--to", str(dst)]) == 2
    assert "--force" in capsys.readouterr().err
    other = dst.with_name("epoch0.ckpt")
    assert ckpt_main(["export", str(tiny_checkpoints["patchgan"]), "--to", str(other)]) == 0
    assert "file `model.ckpt`" in dst.with_name("MODEL_CARD.md").read_text()
    assert "file `epoch0.ckpt`" in dst.with_name("epoch0.MODEL_CARD.md").read_text()
    assert ckpt_main(["export", str(tiny_checkpoints["gan2d3d_sa"]), "--to", str(dst), "--force"]) == 0
    assert "Model card: gan2d3d_sa" in dst.with_name("MODEL_CARD.md").read_text()


@pytest.mark.parametrize("case", ["missing", "truncated", "parent_is_a_file"])
def test_export_errors_are_one_line_and_leave_nothing(tiny_checkpoints, tmp_path, case):
    src, dst = tiny_checkpoints["patchgan"], tmp_path / "new" / "deeper" / "model.ckpt"
    if case == "missing":
        src = tmp_path / "nope.ckpt"
    elif case == "truncated":
        src = tmp_path / "cut.ckpt"
        src.write_bytes(Path(tiny_checkpoints["patchgan"]).read_bytes()[:5000])
    else:
        (tmp_path / "new").write_text("a file where a folder should be")
    r = subprocess.run(
        [sys.executable, "-m", "surrogates.checkpoints", "export", str(src), "--to", str(dst)],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(src if case != "parent_is_a_file" else tmp_path / "new") in err[0]
    assert not (tmp_path / "new" / "deeper").exists()


def test_a_killed_writers_partial_report_is_swept_by_the_next_success(tmp_path):
    from surrogates.atomic import staged_folder

    final = tmp_path / "report"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a pid that no longer exists, as after kill -9
    stale = tmp_path / f".report.partial-{dead.pid}-abc123"
    stale.mkdir()
    (stale / "table.csv").write_text("half")
    live = tmp_path / f".report.partial-{os.getpid()}-zzz"  # a writer still running keeps its stage
    live.mkdir()
    with staged_folder(final) as stage:
        (stage / "summary.md").write_text("ok")
    assert not stale.exists() and live.exists()


def test_report_folders_and_cache_files_are_readable_by_others(tmp_path):
    from evaluation.score.cache import write_entry
    from surrogates.atomic import staged_folder

    old = os.umask(0o022)
    try:
        with staged_folder(tmp_path / "report") as stage:
            (stage / "summary.md").write_text("ok")
        write_entry(tmp_path / "cache" / "x.json", {"a": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "report").stat().st_mode & 0o777 == 0o755
    assert (tmp_path / "cache" / "x.json").stat().st_mode & 0o777 == 0o644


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
    from surrogates.training import train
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
    from surrogates.pipeline import SurrogatePipeline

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


class SigtermAt:
    """A callback that sends this process SIGTERM after batch ``batch`` of epoch ``epoch``
    (what ``timeout`` or a SLURM preemption does)."""

    def __new__(cls, epoch: int, batch: int):
        import signal

        import lightning as L

        class _Kill(L.Callback):
            def on_train_batch_end(self, trainer, pl_module, outputs, b, batch_idx):
                if trainer.current_epoch == epoch and batch_idx == batch:
                    os.kill(os.getpid(), signal.SIGTERM)

        return _Kill()


def test_sigterm_mid_epoch_saves_and_resumes_to_the_same_step_count(small_dataset, tmp_path):
    from surrogates.training import train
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
    from surrogates.checkpoints import CheckpointError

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


def test_a_killed_exports_temporaries_are_swept_by_the_next_one(tiny_checkpoints, tmp_path):
    dst = tmp_path / "ship" / "model.ckpt"
    dst.parent.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    left = [dst.parent / f".model.ckpt.{dead.pid}-abc.tmp", dst.parent / f".MODEL_CARD.md.{dead.pid}-abc.tmp"]
    for p in left:
        p.write_bytes(b"half a file")
    export_checkpoint(tiny_checkpoints["patchgan"], dst)
    assert sorted(p.name for p in dst.parent.iterdir()) == ["MODEL_CARD.md", "model.ckpt"]


def test_timed_checkpoints_and_epoch_ends_share_one_last_ckpt(small_dataset, tmp_path):
    from surrogates.training import train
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
