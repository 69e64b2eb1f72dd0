"""A full disk ends a command with one line naming the file, exit 2, nothing half-written
(issue 40, defect 8). Runs on a 20 KiB tmpfs; skipped where this process may not mount one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def full_disk(tmp_path):
    mnt = tmp_path / "full"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=20k", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip()[:80]}); the disk-full cases need one")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=False)


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_synth_onto_a_full_disk_is_one_line_and_exit_2(full_disk):
    out = full_disk / "x.h5"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "surrogates.data",
            "synth",
            "--resolution",
            "32",
            "--speeds",
            "1:3:1",
            "--angles",
            "0:50:25",
            "--out",
            str(out),
            "--workers",
            "1",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2, r.stderr[-500:]
    errs = [l for l in r.stderr.splitlines() if "error" in l.lower() or "Traceback" in l]
    assert len(errs) == 1 and str(out) in errs[0] and "no space left" in errs[0]
    assert os.listdir(full_disk) == []  # no temporary, no half-written file


def test_a_binary_metrics_file_is_named(tmp_path):
    from surrogates.checkpoints.card import last_metrics

    bad = tmp_path / "metrics.csv"
    bad.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ValueError, match=r"--metrics .*metrics.csv: not a Lightning metrics.csv"):
        last_metrics(bad)
    bad.write_text("epoch,val/psnr\n0,abc\n")
    with pytest.raises(ValueError, match=r"line 2, column 'val/psnr'"):
        last_metrics(bad)


def test_writing_onto_a_folder_names_the_folder(tmp_path):
    from surrogates.atomic import atomic_write_text

    (tmp_path / "out.h5").mkdir()
    with pytest.raises(IsADirectoryError, match=r"out.h5: is a folder"):
        atomic_write_text(tmp_path / "out.h5", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.h5"]


def test_a_full_disk_while_writing_a_report_names_the_report_and_keeps_the_old_one(full_disk):
    from surrogates.atomic import staged_folder

    final = full_disk / "report"
    with staged_folder(final) as stage:
        (stage / "summary.md").write_text("old")
    with pytest.raises(OSError, match=r"report: no space left on device while writing it; the previous one is kept"):
        with staged_folder(final) as stage:
            (stage / "big.bin").write_bytes(b"x" * 64 * 1024)
    assert (final / "summary.md").read_text() == "old"
    assert sorted(p.name for p in full_disk.iterdir()) == ["report"]
