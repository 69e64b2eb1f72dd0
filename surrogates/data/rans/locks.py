"""One owner per case folder and per mesh: a lock file beside it, taken atomically.

The lock file ``<name>.lock`` holds its owner's PID, host and process start time (JSON). It is
created with ``O_CREAT | O_EXCL``, so of two builds (or SLURM shards) only one gets it. A lock
whose owner is gone is stale and is taken over: on this host, when the PID no longer runs or runs
another program (its start time differs: the PID was reused); from another host a lock is never
judged stale here (that machine's build may still run) and the message says how to release it.
"""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path


def _start_time(pid: int) -> str | None:
    """Kernel start time of ``pid`` (clock ticks since boot) or None when it does not run."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


@dataclass(frozen=True)
class Owner:
    pid: int
    host: str
    start: str | None

    @staticmethod
    def me() -> "Owner":
        return Owner(os.getpid(), socket.gethostname(), _start_time(os.getpid()))

    def alive(self) -> bool:
        """False only when this host can tell the owner is gone."""
        if self.host != socket.gethostname():
            return True
        start = _start_time(self.pid)
        return start is not None and (self.start is None or start == self.start)

    def describe(self) -> str:
        return f"PID {self.pid} on {self.host}"


class LockHeld(RuntimeError):
    """The lock belongs to a live owner (``owner``)."""

    def __init__(self, path: Path, owner: Owner):
        super().__init__(f"{path}: held by {owner.describe()}")
        self.path, self.owner = path, owner


def read_owner(path: Path) -> Owner | None:
    """The owner recorded in lock file ``path``; None when the file is gone or unreadable."""
    try:
        d = json.loads(Path(path).read_text())
        return Owner(int(d["pid"]), str(d["host"]), d.get("start"))
    except (OSError, ValueError, KeyError, TypeError):
        return None


class Lock:
    """``with Lock(path):`` owns ``path`` (a ``.lock`` file) for the block.

    ``acquire()`` raises :class:`LockHeld` when a live owner has it; ``wait=True`` polls until it
    is free. A lock file left by a dead owner is removed and taken."""

    def __init__(self, path: str | Path, owner: Owner | None = None):
        self.path = Path(path)
        self.owner = owner or Owner.me()
        self.held = False

    def _try(self) -> bool:
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w") as fh:
            json.dump(
                {
                    "pid": self.owner.pid,
                    "host": self.owner.host,
                    "start": self.owner.start,
                    "since": time.strftime("%Y-%m-%dT%H:%M:%S"),
                },
                fh,
            )
        self.held = True
        return True

    def acquire(self, wait: bool = False, poll_s: float = 2.0) -> "Lock":
        while True:
            if self._try():
                return self
            holder = read_owner(self.path)
            if holder is None:
                # half-written by an owner killed between create and write, or just released
                if _older_than(self.path, 10.0):
                    _unlink(self.path)
                time.sleep(0.05)
                continue
            if holder == self.owner:
                self.held = True  # re-entrant for one owner
                return self
            if not holder.alive():
                _unlink(self.path)
                continue
            if not wait:
                raise LockHeld(self.path, holder)
            time.sleep(poll_s)

    def release(self) -> None:
        if self.held and read_owner(self.path) == self.owner:
            _unlink(self.path)
        self.held = False

    def __enter__(self) -> "Lock":
        return self.acquire(wait=True)

    def __exit__(self, *exc) -> None:
        self.release()


def _older_than(path: Path, seconds: float) -> bool:
    try:
        return time.time() - path.stat().st_mtime > seconds
    except OSError:
        return False


def _unlink(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass
