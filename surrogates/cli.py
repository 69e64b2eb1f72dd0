"""How every command line of the project reports bad input: one line naming the option or file,
exit status 2, no traceback. Anything else (a bug) still raises with its traceback; so does any
error with ``WAKEPLAN_TRACEBACK=1`` set."""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from typing import Callable, Iterator


# Errors the code raises on purpose for bad input (each message names the file or option), the
# OS's answers about files (missing, not writable, disk full) and a training loss gone NaN.
class ExternalToolError(RuntimeError):
    """An external program (the CFD solver) missing or failing; the message names the step and case."""


EXPECTED = (ValueError, OSError, KeyError, ImportError, FloatingPointError, ExternalToolError)


def one_line(exc: BaseException) -> str:
    msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{exc.filename}: {msg}"
    return msg.splitlines()[0] if msg else type(exc).__name__


@contextlib.contextmanager
def one_line_errors(prog: str) -> Iterator[None]:
    """Turn an expected error inside the block into ``prog: error: <message>`` and exit 2."""
    try:
        yield
    except Exception as exc:
        # Hydra wraps what a constructor raised while instantiating the config
        cause = exc
        while type(cause).__name__ == "InstantiationException" and cause.__cause__ is not None:
            cause = cause.__cause__
        if not isinstance(cause, EXPECTED) and type(cause).__name__ != "MisconfigurationException":
            raise  # (Lightning's MisconfigurationException is its word for a bad trainer option)
        exc = cause
        if os.environ.get("WAKEPLAN_TRACEBACK"):
            raise
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
            # After a write failed on a full disk, HDF5 keeps the file open and h5py crashes the
            # interpreter's teardown (exit 139). The temporary is already removed: skip teardown.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(2)
        sys.exit(2)


def run_cli(fn: Callable[[], int | None], prog: str) -> int:
    """Run ``fn``; on an expected error print ``prog: error: <message>`` and return 2."""
    try:
        with one_line_errors(prog):
            return int(fn() or 0)
    except SystemExit as stop:
        if isinstance(stop.code, str):  # sys.exit("message")
            print(f"{prog}: error: {stop.code}", file=sys.stderr)
            return 2
        return int(stop.code or 0)


def whole(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type``: a whole number in ``lo..hi``, else argparse's one-line usage error."""
    import argparse

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(
                f"expected a whole number in {lo}..{hi if hi is not None else 'any'}, got {v}"
            )
        return v

    return parse
