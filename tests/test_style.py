"""The line-length rule (120 characters, pyproject.toml [tool.ruff]) holds for every module."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_line_length_passes():
    # ruff is in the dev extra (make install); its absence is a broken install, not a skip
    res = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)], capture_output=True, text=True
    )
    assert res.returncode == 0, f"ruff check (line length 120, pyproject.toml):\n{res.stdout}{res.stderr}"
