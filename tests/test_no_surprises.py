"""Evaluation leaves nothing behind when killed, and never a half-written report."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").exists(), reason="reads /proc to find the workers")
def test_kill_9_leaves_no_orphan_workers(small_dataset, tmp_path):
    cmd = [
        sys.executable,
        str(ROOT / "evaluate.py"),
        "resolution=32",
        f"dataset={small_dataset}",
        f"eval.run_dir={tmp_path / 'run'}",
        "eval.n_jobs=2",
        "eval.progress=false",
        "ckpt=[]",
        "fid_encoder=null",
        "path_nn.current_nn=null",
        "path_nn.cfd_nn=null",
        "eval.n_starts=36",
    ]
    proc = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    workers: list[int] = []
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        # spawn starts a resource tracker too; the workers are the children running the spawn main
        workers = [c for c in _children(proc.pid) if b"spawn_main" in (Path("/proc") / str(c) / "cmdline").read_bytes()]
        if len(workers) >= 2:
            break
        time.sleep(0.2)
    assert len(workers) >= 2, "the evaluation never started its workers"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers), f"workers {workers} outlived their parent"


def test_report_folder_is_swapped_in_whole(tmp_path):
    from surrogates.atomic import staged_folder

    final = tmp_path / "report"
    with staged_folder(final) as stage:
        (stage / "summary.md").write_text("first")
        (stage / "table.csv").write_text("a")
    assert (final / "summary.md").read_text() == "first"
    with pytest.raises(RuntimeError):
        with staged_folder(final) as stage:
            (stage / "table.csv").write_text("new")
            raise RuntimeError("killed while writing the report")
    assert (final / "table.csv").read_text() == "a" and (
        final / "summary.md"
    ).read_text() == "first"  # old report intact
    assert [p.name for p in tmp_path.iterdir()] == ["report"]  # nothing partial left beside it
    with staged_folder(final) as stage:
        (stage / "summary.md").write_text("second")
    assert sorted(p.name for p in final.iterdir()) == ["summary.md"]  # the new report replaces the old whole


def test_temporary_names_are_unique_per_writer(tmp_path):
    import threading

    from evaluation.report.table import Table

    t = Table("x", ["a"], [[1.0]])
    errors = []

    def write(k):
        try:
            for _ in range(30):
                Table("x", ["a"], [[float(k)]]).write(tmp_path, "table_energy_j")
        except Exception as exc:  # noqa: BLE001 - collect for the assertion
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    [th.start() for th in threads]
    [th.join() for th in threads]
    assert not errors
    assert not list(tmp_path.glob(".*tmp"))
    # each file is one writer's whole table, never a mix of two
    assert (tmp_path / "table_energy_j.csv").read_bytes() in {
        Table("x", ["a"], [[float(k)]]).to_csv().encode() for k in range(4)
    }
    assert t.to_csv() != Table("x", ["a"], [[2.0]]).to_csv()
