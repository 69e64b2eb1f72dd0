"""Evaluation worker processes: what each one runs before its first job."""

from __future__ import annotations

import os
import time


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
