"""A condition split recorded in a file: ``{"train": [[U m/s, theta deg], ...], "val": [...],
"test": [...]}``, e.g. ``datasets/rans/split_128.json``. A dataset that grows keeps the split of
its old conditions (a model trained on them stays evaluated on conditions it never saw) when the
file lists every condition, old and new, under its label."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .ranges import condition_key as _key

SPLITS = ("train", "val", "test")


def read_split_file(
    path: str | Path, speed: np.ndarray, angle: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(train, val, test) index arrays of a dataset's conditions (``speed``, ``angle`` (N,)) that
    ``path`` records. ValueError naming the file when it lists a condition twice, lists one the
    dataset lacks, or leaves one of the dataset's conditions out."""
    path = Path(path)
    try:
        rec = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: split file not found (data.split_file)") from None
    except ValueError as exc:
        raise ValueError(
            f'{path}: not JSON ({exc}); expected {{"train": [[U, theta], ...], "val": [...], "test": [...]}}'
        ) from None
    if not isinstance(rec, dict) or set(rec) - set(SPLITS) or not set(rec):
        raise ValueError(
            f"{path}: expected the keys {list(SPLITS)}, got "
            f"{sorted(rec) if isinstance(rec, dict) else type(rec).__name__}"
        )
    label: dict[tuple[float, float], str] = {}
    for name in SPLITS:
        for pair in rec.get(name, []):
            if not (isinstance(pair, (list, tuple)) and len(pair) == 2):
                raise ValueError(f"{path}: {name}: expected [speed m/s, angle deg] pairs, got {pair!r}")
            k = _key(*pair)
            if k in label:
                raise ValueError(
                    f"{path}: condition (U={k[0]:g} m/s, {k[1]:g} deg) listed under both {label[k]} and {name}"
                )
            label[k] = name
    keys = [_key(s, a) for s, a in zip(speed, angle)]
    unlisted = [k for k in keys if k not in label]
    if unlisted:
        shown = ", ".join(f"({s:g}, {a:g})" for s, a in unlisted[:5])
        raise ValueError(
            f"{path}: {len(unlisted)} of the dataset's conditions are in no split "
            f"({shown}{', ...' if len(unlisted) > 5 else ''}); "
            "expected every (U, theta) of the file under train, val or test"
        )
    missing = sorted(set(label) - set(keys))
    if missing:
        raise ValueError(
            f"{path}: lists {len(missing)} conditions the dataset lacks (first: "
            f"U={missing[0][0]:g} m/s, {missing[0][1]:g} deg)"
        )
    return tuple(np.array([i for i, k in enumerate(keys) if label[k] == name], int) for name in SPLITS)


def split_record(speed: np.ndarray, angle: np.ndarray, split) -> dict:
    """The JSON-able form :func:`read_split_file` reads (a checkpoint's conditions record holds
    it too): ``{"train": [[U, theta], ...], "val": [...], "test": [...]}``."""
    pairs = lambda idx: [[round(float(speed[i]), 4), round(float(angle[i]), 4)] for i in idx]  # noqa: E731
    return {"train": pairs(split.train), "val": pairs(split.val), "test": pairs(split.test)}
