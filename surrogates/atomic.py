"""Atomic writes: every file and report folder the project writes appears whole or not at all.

One permission policy for all of them: what the user's umask gives any file they create
(usually 0644 files and 0755 folders), not the 0600 / 0700 that ``tempfile`` uses, so a
colleague on the same cluster can read a report, a cache entry or a shipped checkpoint.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Iterator


def user_mode(directory: bool = False) -> int:
    """Permission bits a new file (or folder) gets from the process umask."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if directory else 0o666) & ~mask


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (unique to this process and call); when the block
    succeeds it gets the user's permissions and is renamed onto ``path``; on any error it is
    removed and ``path`` is untouched."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, f"{path}: is a folder; expected the path of a file to write")
    tmp = temporary_file(path, suffix)
    try:
        yield tmp
        os.chmod(tmp, user_mode())
        fsync_path(tmp)  # the data is on disk before the name points at it (a power cut keeps the old file)
        os.replace(tmp, path)
        fsync_path(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()
    remove_stale(path)


def fsync_path(path: Path) -> None:
    """Flush a file's (or a folder's entries') writes to disk; a no-op where the system refuses."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems cannot fsync a folder
        pass
    finally:
        os.close(fd)


def atomic_write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def read_json_object(path: str | Path, what: str, error: type[Exception] = ValueError) -> dict:
    """The JSON object in ``path`` (``what`` names what it should hold in the messages); ``error``
    naming the file when it is not JSON or not an object."""
    import json

    path = Path(path)
    try:
        obj = json.loads(path.read_text())
    except ValueError as err:
        raise error(f"{path}: not valid JSON ({err}); expected {what}") from None
    if not isinstance(obj, dict):
        raise error(f"{path}: holds {type(obj).__name__}; expected a JSON object ({what})")
    return obj


def temporary_file(path: Path, suffix: str = ".tmp") -> Path:
    """An empty ``.<name>.<pid>-<random><suffix>`` beside ``path``: the pid lets a later writer
    tell a killed writer's leftover from a live one's."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}-", suffix=suffix, dir=path.parent)
    except OSError as err:  # name the file asked for, not a temporary one
        raise type(err)(err.errno, f"{path}: cannot write in {path.parent} ({err.strerror})") from None
    os.close(fd)
    return Path(tmp)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def remove_stale(path: Path) -> list[Path]:
    """Remove what writers that no longer exist (``kill -9``) left beside ``path``: temporaries
    ``.<name>.<pid>-*`` and stage folders ``.<name>.partial-<pid>-*`` / ``.<name>.old-<pid>``.
    Those of live writers stay."""
    removed = []
    for p in path.parent.glob(f".{glob.escape(path.name)}.*"):
        tag = p.name[len(path.name) + 2 :]
        for kind in ("partial-", "old-"):
            tag = tag.removeprefix(kind)
        pid = tag.split("-")[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            removed.append(p)
    return removed


@contextlib.contextmanager
def staged_folder(final: str | Path) -> Iterator[Path]:
    """Write a folder under a temporary name unique to this process and swap it in whole on
    success, so an interrupted writer never leaves new tables beside an old summary; leftovers
    of killed writers are swept on the next success."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-{os.getpid()}-", dir=final.parent))
    os.chmod(stage, user_mode(directory=True))
    try:
        yield stage
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
            raise OSError(
                errno.ENOSPC, f"{final}: no space left on device while writing it; the previous one is kept"
            ) from None
        raise
    try:
        with _swap_lock(final):  # a second writer of the same folder waits here, never interleaves
            old = None
            if final.exists() or final.is_symlink():
                old = final.with_name(f".{final.name}.old-{os.getpid()}-{time.monotonic_ns()}")
                os.replace(final, old)
            for f in stage.rglob("*"):
                if f.is_file():
                    fsync_path(f)
            os.replace(stage, final)
            fsync_path(final.parent)
    finally:
        if stage.exists():  # the swap itself failed: no stage folder is left behind
            shutil.rmtree(stage, ignore_errors=True)
    if old is not None:
        if old.is_symlink():
            old.unlink()
        else:
            shutil.rmtree(old, ignore_errors=True)
    remove_stale(final)


@contextlib.contextmanager
def _swap_lock(final: Path) -> Iterator[None]:
    """An exclusive advisory lock (flock) on the folder that holds ``final``: no lock file is left."""
    import fcntl

    fd = os.open(final.parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
