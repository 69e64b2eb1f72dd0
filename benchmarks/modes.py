"""A benchmark's optional modes: ``python benchmarks/training.py --gpu-check ...`` runs the ``main``
of the sibling module named for ``--gpu-check`` with the remaining arguments."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def run_modes(modes: dict[str, str], default) -> int:
    """``modes``: first argument -> sibling module name; anything else runs ``default()``."""
    argv = sys.argv[1:]
    if argv and argv[0] in modes:
        name = modes[argv[0]]
        spec = importlib.util.spec_from_file_location(f"benchmarks.{name}", Path(__file__).with_name(f"{name}.py"))
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return int(module.main(argv[1:]) or 0)
    return int(default() or 0)
