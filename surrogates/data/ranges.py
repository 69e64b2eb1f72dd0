"""Condition ranges: ``LO:HI:STEP`` and comma lists of speeds (m/s) and angles (deg)."""

from __future__ import annotations

import numpy as np

MAX_VALUES = 100_000  # values of one range, and conditions of one grid (WAKESET has 550)


def condition_key(speed: float, angle: float) -> tuple[float, float]:
    """(speed m/s, angle deg) rounded to 1e-3: one condition, whichever file or record it came from."""
    return (round(float(speed), 3), round(float(angle), 3))


def condition_grid(speeds: str = "0.1:5.0:0.1", angles: str = "0:50:5") -> tuple[np.ndarray, np.ndarray]:
    """All (speed, angle) pairs of two inclusive ``LO:HI:STEP`` ranges, speed-major order."""
    s = parse_range(speeds, "speeds")
    a = parse_range(angles, "angles")
    if s.size * a.size > MAX_VALUES:
        raise ValueError(
            f"--speeds x --angles: {s.size} x {a.size} = {s.size * a.size} conditions; expected at most {MAX_VALUES}"
        )
    ss, aa = np.meshgrid(s, a, indexing="ij")
    return ss.ravel().astype(np.float32), aa.ravel().astype(np.float32)


def parse_range(text: str, name: str) -> np.ndarray:
    """Parse an inclusive ``LO:HI:STEP`` range, a comma list ``A,B,C`` or a single value into a
    rounded array."""
    if isinstance(text, int) and not isinstance(text, bool) and text > 60:
        raise ValueError(
            f"{_opt(name)}: got the integer {text}; quote LO:HI:STEP in YAML (unquoted 1:4:1 is read as base 60)"
        )
    seq = not isinstance(text, (str, bytes, int, float)) and hasattr(text, "__iter__")
    if seq or "," in str(text):
        items = list(text) if seq else str(text).split(",")
        if len(items) > MAX_VALUES:
            raise ValueError(f"{_opt(name)}: {len(items)} values; expected at most {MAX_VALUES}")
        try:
            vals = np.round(np.array([float(v) for v in items]), 6)
        except ValueError:
            raise ValueError(f"{_opt(name)}: expected a comma list of numbers, got {text!r}") from None
        if not np.isfinite(vals).all():
            raise ValueError(f"{_opt(name)}: expected finite numbers, got {text!r}")
        return vals
    parts = str(text).split(":")
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        raise ValueError(f"{_opt(name)}: expected LO:HI:STEP numbers, got {text!r}") from None
    if not np.isfinite(vals).all():
        raise ValueError(f"{_opt(name)}: expected finite numbers, got {text!r}")
    if len(vals) == 1:
        return np.array(vals)
    if len(vals) != 3 or vals[2] <= 0 or vals[1] < vals[0]:
        raise ValueError(f"{_opt(name)}: expected LO:HI:STEP with STEP > 0 and HI >= LO, got {text!r}")
    lo, hi, step = vals
    n = np.floor((hi - lo) / step + 1e-6) + 1
    if n > MAX_VALUES:  # counted before anything is allocated
        raise ValueError(f"{_opt(name)}: {text!r} has {n:.3g} values; expected at most {MAX_VALUES}")
    return np.round(lo + step * np.arange(int(n)), 6)


def _opt(name: str) -> str:
    """How an option is named in a message: ``--speeds`` on a command line, ``eval.speeds`` in a config."""
    return name if "." in name else f"--{name}"
