"""Processes of a RANS build that never outlive it.

Three generations: the build (the command), one worker process per case being solved, and the
OpenFOAM tool a worker runs. Each child dies with its parent (Linux ``PR_SET_PDEATHSIG``), so a
build killed with SIGKILL (the OOM killer) takes its workers and their solvers with it; a build
stopped by SIGINT or SIGTERM ends its workers itself (each worker is its own process group and
ends its solver before it exits). A stopped run never records anything against a condition.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from pathlib import Path

from ...cli import ExternalToolError

_PR_SET_PDEATHSIG = 1
KILLED_BY_MACHINE = {signal.SIGKILL, signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT}


class Stopped(BaseException):
    """The build, or this worker, was asked to stop (SIGTERM, SIGHUP); not an error of the case."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class MachineFault(ExternalToolError):
    """A fault of the machine, not of the condition (no space, an unusable folder, a solver killed
    from outside): the build stops with this one line and records nothing against the condition."""


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent exits (Linux; else no-op)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _raise_stopped(signum, frame):
    raise Stopped(signum)


def stop_on_signals() -> dict:
    """SIGTERM and SIGHUP raise :class:`Stopped` in the main thread; returns the old handlers."""
    old = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        old[sig] = signal.signal(sig, _raise_stopped)
    return old


def restore_signals(old: dict) -> None:
    for sig, handler in old.items():
        signal.signal(sig, handler)


def _child_setup() -> None:  # runs in the forked child, before exec
    die_with_parent(signal.SIGKILL)


def run_child(
    cmd: list[str], cwd: Path, log: Path, env: dict, timeout: float | None, poll=None, poll_s: float = 5.0
) -> int:
    """Run ``cmd`` with output to ``log``; its return code (negative: killed by that signal).

    ``poll`` (a callable) is called every ``poll_s`` seconds while the child runs. Any
    interruption of this process (Ctrl-C, :class:`Stopped`) ends the child first, so it never runs
    on alone. ``subprocess.TimeoutExpired`` is raised after the child is ended."""
    import time

    t0 = time.monotonic()
    with open(log, "w") as fh:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, env=env, preexec_fn=_child_setup)
        try:
            while True:
                left = None if timeout is None else timeout - (time.monotonic() - t0)
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired(cmd, timeout)
                try:
                    return proc.wait(timeout=poll_s if left is None else min(poll_s, left))
                except subprocess.TimeoutExpired:
                    if poll is not None:
                        poll()
        except BaseException:
            end_process(proc)
            raise


def end_process(proc: subprocess.Popen, grace_s: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``grace_s``; waits for it."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def signal_name(rc: int) -> str | None:
    """``SIGKILL`` for a return code of a process killed by a signal (negative, or 128 + n from
    mpirun), else None."""
    n = -rc if rc < 0 else rc - 128 if 128 < rc < 160 else None
    try:
        return None if n is None else signal.Signals(n).name
    except ValueError:
        return None


def killed_from_outside(rc: int) -> bool:
    name = signal_name(rc)
    return name is not None and signal.Signals[name] in KILLED_BY_MACHINE


def end_group(pid: int, grace_s: float = 20.0) -> None:
    """End process group ``pid`` (a worker and its solver): SIGTERM, then SIGKILL after ``grace_s``."""
    import time

    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        t0 = time.monotonic()
        while time.monotonic() - t0 < wait:
            try:
                os.killpg(pid, 0)
            except (ProcessLookupError, PermissionError):
                return
            time.sleep(0.1)


def stop_workers(running: dict) -> None:
    """End every running worker's process group (worker and solver) and release their locks."""
    for proc, _, _ in running.values():
        _signal_group(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + 30.0
    for proc, _, _ in running.values():
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc, _, lock in running.values():
        if proc.is_alive():
            _signal_group(proc.pid, signal.SIGKILL)
            proc.join(5)
        lock.release()
    running.clear()


def _signal_group(pid: int, sig: int) -> None:
    """``sig`` to the worker's group, and to the worker itself (still starting: not yet a group)."""
    for kill in (os.killpg, os.kill):
        try:
            kill(pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
