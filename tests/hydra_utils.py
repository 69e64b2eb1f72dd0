"""The test suite's config composition: the project's own (scripts use it too)."""

from pathlib import Path

from surrogates.config import compose_cfg  # noqa: F401

CONF = str(Path(__file__).resolve().parents[1] / "conf")
