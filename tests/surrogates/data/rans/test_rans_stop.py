"""Stopping a RANS build (SIGINT to its group, SIGTERM, kill -9), two builds on one folder, and
the case locks: the CLI runs as a separate process against the fake OpenFOAM."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from surrogates.data.rans.locks import Lock, LockHeld, Owner
from tests.rans_fake import REPO, ROOT, _cli


def test_locks_are_exclusive_and_a_dead_owners_lock_is_taken_over(tmp_path):
    path = tmp_path / "c.lock"
    a = Lock(path).acquire()
    other = Owner(os.getpid() + 10**6, a.owner.host, None)  # a PID that does not run
    with pytest.raises(LockHeld):
        Lock(path, Owner(os.getppid(), a.owner.host, None)).acquire()  # a live owner
    a.release()
    path.write_text(json.dumps({"pid": other.pid, "host": other.host, "start": None}))
    assert Lock(path).acquire().held  # stale: taken
    far = Owner(1, "another-host", None)
    path.unlink()
    path.write_text(json.dumps({"pid": 1, "host": far.host, "start": None}))
    with pytest.raises(LockHeld, match="PID 1 on another-host"):
        Lock(path).acquire()


# ---- stopping a build: the CLI as a separate process, signals as a user or the system sends them


def _spawn_build(tmp_path, *extra, speeds="2,3", out="r.h5", sleep="0.05"):
    env = dict(os.environ, FAKE_FOAM_SLEEP=sleep, PYTHONPATH=str(REPO))
    cmd = [sys.executable, "-m", "surrogates.data", *_cli(tmp_path, *extra, speeds=speeds, out=out)]
    return subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )


def _wait_for_solver(foam, timeout=60):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        pids = list(foam.pids.glob("*")) if foam.pids.exists() else []
        if pids:
            return int(pids[0].name)
        time.sleep(0.05)
    raise AssertionError("the solver never started")


def _gone(pid, timeout=30.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        if Path(f"/proc/{pid}/stat").exists() and Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] == "Z":
            return True  # a zombie: ended, waiting to be reaped by init
        time.sleep(0.1)
    return False


@pytest.mark.parametrize("how,code", [("SIGINT", 130), ("SIGTERM", 143), ("SIGKILL", None)])
@pytest.mark.slow  # builds in spawned workers, 6-11 s each: the fast suite stays under 5 min
def test_a_stopped_build_leaves_no_process_records_nothing_and_resumes(tmp_path, foam, how, code):
    """Ctrl-C (SIGINT to the process group), SIGTERM to the build alone, kill -9 (the OOM killer)."""
    proc = _spawn_build(tmp_path)
    solver_pid = _wait_for_solver(foam)
    worker_pid = int(Path(f"/proc/{solver_pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    assert worker_pid != proc.pid  # the solver runs under a worker process
    time.sleep(0.3)  # mid-solve
    if how == "SIGINT":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, getattr(signal, how))
    out, err = proc.communicate(timeout=90)
    if code is not None:
        assert proc.returncode == code, err
        assert "Traceback" not in err
        assert "not recorded; run the same command again to resume" in err
    assert _gone(solver_pid), "the solver outlived the build"
    assert _gone(worker_pid), "the worker outlived the build"
    assert not list((tmp_path / ROOT).glob("U*/provenance.json"))  # the interrupted case: nothing recorded
    # resume: the interrupted case is solved, the build ends complete
    again = _spawn_build(tmp_path, sleep="0")
    out, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert "2 of 2 conditions" in out


@pytest.mark.slow  # builds in spawned workers, 6-11 s each: the fast suite stays under 5 min
def test_two_builds_on_one_cases_folder_both_end_complete_each_case_solved_once(tmp_path, foam):
    a = _spawn_build(tmp_path, out="a.h5", speeds="1,2,3,4")
    b = _spawn_build(tmp_path, out="b.h5", speeds="1,2,3,4")
    out_a, err_a = a.communicate(timeout=180)
    out_b, err_b = b.communicate(timeout=180)
    assert a.returncode == 0 and b.returncode == 0, (err_a, err_b)
    assert "4 of 4 conditions" in out_a and "4 of 4 conditions" in out_b
    assert sorted(foam.runs()) == ["U1.000_A0.000", "U2.000_A0.000", "U3.000_A0.000", "U4.000_A0.000"]
    assert len(foam.runs("blockMesh")) == 3  # one per layer band (low, mid, high), built once
