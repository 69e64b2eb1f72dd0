"""The test suite's config composition: the project's own (scripts use it too)."""

from surrogates.config import compose_cfg  # noqa: F401
