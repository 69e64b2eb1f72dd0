"""Evaluation worker processes: what each one runs before its first job."""

from __future__ import annotations

import os
import sys
import time

# glibc's mallopt parameters (malloc.h) and its largest mmap threshold on 64-bit (32 MiB)
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD_MAX = 32 << 20
GLIBC_DEFAULT_THRESHOLD = 128 << 10


def start_worker(parent_pid: int) -> None:
    """Worker initializer: :func:`end_with_parent` and :func:`retain_freed_memory`."""
    end_with_parent(parent_pid)
    retain_freed_memory()


def retain_freed_memory(enabled: bool = True) -> bool:
    """Keep freed blocks of up to 32 MiB in the process for the next allocation (glibc on Linux;
    returns whether it was set). By default glibc maps every block over its threshold afresh
    from the kernel and unmaps it on free, so each 8 MiB activation of a 64^3 generator and each
    work array of the 128^3 search starts as page faults: about 12 000 per prediction and 11 000
    per search, 25 ms of a 95 ms PatchGAN prediction at 64^3 on the AMD EPYC (the PyTorch CPU
    tuning guide's advice, a caching allocator, without preloading one). The process keeps its
    peak memory instead of returning it between jobs. ``enabled=False`` sets glibc's default
    thresholds (128 KiB) back, for before/after timings in one process.
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc (musl): its own allocator policy stays
        return False
    mmap_at, trim_at = (
        (MMAP_THRESHOLD_MAX, 4 * MMAP_THRESHOLD_MAX) if enabled else (GLIBC_DEFAULT_THRESHOLD, GLIBC_DEFAULT_THRESHOLD)
    )
    return bool(libc.mallopt(M_MMAP_THRESHOLD, mmap_at) == 1 and libc.mallopt(M_TRIM_THRESHOLD, trim_at) == 1)


def end_with_parent(parent_pid: int) -> None:
    """Worker initializer: a worker dies with its parent, even after ``kill -9`` (Linux: the
    kernel's parent-death signal; elsewhere a thread that polls the parent pid)."""
    import signal
    import sys
    import threading

    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)

    def watch():
        while True:
            time.sleep(2.0)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="end-with-parent").start()
