"""Row and run names are labels, never paths: one checked rule for every name that ends up in a
folder or file name (report folders, cache folders, VTK files, run folders).

A name is 1-80 characters of letters, digits, ``_``, ``-`` and ``+``, in parts joined by single
dots (an ensemble row is ``<group>.<combine>``), starting with a letter or digit: no ``/``, no
``..``, no absolute path, nothing hidden. The built-in rows' names are reserved, so a surrogate
can never be filed, cached or tabulated as ``current`` or ``cfd``.
"""

from __future__ import annotations

import re

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_+\-]*(\.[A-Za-z0-9_+\-]+)*$")
MAX_LENGTH = 80
# the built-in rows, the report's own folder names, and the labels the report gives rows itself
RESERVED = frozenset(
    {"current", "cfd", "cfd_paper_astar", "oracle_truth", "oracle_current", "baselines", "cache", "report"}
)


def check_name(name, where: str, *, reserved: bool = True) -> str:
    """``name`` as a str when it is a valid label, else ValueError naming ``where`` and the rule."""
    text = str(name)
    if len(text) > MAX_LENGTH or not NAME.match(text):
        raise ValueError(
            f"{where}: {text[:120]!r} is not a valid name: expected 1-{MAX_LENGTH} letters, digits, _ - + "
            "in dot-separated parts, starting with a letter or digit (a name is a label, never a path)"
        )
    if reserved and text.lower() in RESERVED:
        raise ValueError(f"{where}: {text!r} is the name of a built-in row ({', '.join(sorted(RESERVED))}); rename it")
    return text


def check_unique(names, where: str = "rows") -> None:
    """Two rows may never share a name (case-insensitively: some filesystems fold case)."""
    seen: dict[str, str] = {}
    for n in names:
        key = str(n).lower()
        if key in seen:
            raise ValueError(
                f"{where}: two rows are named {seen[key]!r} and {n!r}; rename one (rows are told "
                "apart by name in every table and folder)"
            )
        seen[key] = str(n)


def check_overrides(argv, keys) -> None:
    """Check the name-valued ``key=value`` command-line overrides before Hydra turns them into
    folders (its own error for a bad folder name is a traceback)."""
    for arg in argv:
        key, eq, value = str(arg).lstrip("+~").partition("=")
        if eq and key in keys:
            check_name(value, key, reserved=False)
