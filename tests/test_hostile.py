"""Hostile inputs: checkpoints that try to run code, exports that fail half-way, bad options.

Each test here failed on c157e0c (see the issue's numbered cases)."""

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from surrogates.checkpoints.export import export_checkpoint
from surrogates.checkpoints.export import main as ckpt_main
from surrogates.checkpoints.loading import CheckpointError, load_module, read_checkpoint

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
