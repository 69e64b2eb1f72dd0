"""Report folders swapped in whole, by several writers at once (issue 40, defect 9)."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

WRITER = """
import sys
from surrogates.atomic import staged_folder
final, tag, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
for i in range(n):
    with staged_folder(final) as stage:
        (stage / "a.txt").write_text(f"{tag}-{i}")
        (stage / "b.txt").write_text(f"{tag}-{i}")
"""


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_concurrent_writers_never_fail_and_leave_no_stage_folders(tmp_path):
    final = tmp_path / "report" / "patchgan"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", WRITER, str(final), f"w{k}", "60"], cwd=REPO, stderr=subprocess.PIPE, text=True
        )
        for k in range(4)
    ]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    a, b = (final / "a.txt").read_text(), (final / "b.txt").read_text()
    assert a == b and a.endswith("-59")  # one writer's whole folder, never a mix
    left = sorted(p.name for p in final.parent.iterdir() if p.name != final.name)
    assert left == [], left


def test_a_symlinked_report_folder_is_replaced_without_leftovers(tmp_path):
    from surrogates.atomic import staged_folder

    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    final = tmp_path / "report" / "patchgan"
    final.parent.mkdir()
    final.symlink_to(target)
    with staged_folder(final) as stage:
        (stage / "a.txt").write_text("new")
    assert (final / "a.txt").read_text() == "new" and not final.is_symlink()
    assert (target / "keep.txt").read_text() == "mine"  # the link's target is never deleted
    assert sorted(p.name for p in final.parent.iterdir()) == ["patchgan"]


def test_an_atomic_write_is_flushed_to_disk_before_it_is_renamed(tmp_path, monkeypatch):
    import os

    from surrogates import atomic

    synced, order = [], []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(
        atomic.os,
        "fsync",
        lambda fd: (synced.append(os.readlink(f"/proc/self/fd/{fd}")), order.append("fsync"), real_fsync(fd)),
    )
    monkeypatch.setattr(atomic.os, "replace", lambda a, b: (order.append("replace"), real_replace(a, b)))
    atomic.atomic_write_text(tmp_path / "a.json", "{}")
    assert (tmp_path / "a.json").read_text() == "{}"
    # the temporary file first, then the rename, then the folder that holds the new name
    assert order == ["fsync", "replace", "fsync"]
    assert synced[0].startswith(str(tmp_path / ".a.json.")) and synced[1] == str(tmp_path)
