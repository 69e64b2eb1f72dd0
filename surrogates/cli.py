"""How every command line of the project reports bad input: one line naming the option or file,
exit status 2, no traceback. Anything else (a bug) still raises with its traceback."""

from __future__ import annotations

import sys
from typing import Callable

# Errors the code raises on purpose for bad input (each message names the file or option), and
# the OS's answers about files: missing, not writable, disk full.
EXPECTED = (ValueError, OSError, KeyError, ImportError)


def run_cli(fn: Callable[[], int | None], prog: str) -> int:
    """Run ``fn``; on an expected error print ``prog: error: <message>`` to stderr and return 2."""
    try:
        return int(fn() or 0)
    except EXPECTED as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in str(exc):
            msg = f"{exc.filename}: {exc}"
        print(f"{prog}: error: {msg}", file=sys.stderr)
        return 2
