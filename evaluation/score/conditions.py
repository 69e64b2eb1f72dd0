"""Which conditions each evaluated checkpoint has seen (docs/evaluation.md).

A condition is identified by (source, speed, angle): the synthetic generator at another
resolution, or the same WAKESET runs re-imported, are the same conditions, so a 64^3-trained
model planning on the 128^3 file keeps its test split; conditions of another source are
``unseen``. Every checkpoint records the (speed, angle) pairs it trained and validated on
(``surrogates.checkpoints.loading.checkpoint_conditions``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from surrogates.data.ranges import condition_key as _key

SPLITS = ("train", "val", "test", "unseen")
HELD_OUT = ("test", "unseen")
CONDITION_SETS = ("test", "train", "val", "all")


@dataclass(frozen=True)
class Provenance:
    """The conditions one checkpoint trained and validated on."""

    path: str
    source: str
    train: frozenset
    val: frozenset

    @classmethod
    def of(cls, path: str | Path) -> "Provenance":
        from surrogates.checkpoints.loading import checkpoint_conditions

        rec = checkpoint_conditions(path)
        return cls(
            str(path),
            str(rec["source"]),
            frozenset(_key(*p) for p in rec["train"]),
            frozenset(_key(*p) for p in rec["val"]),
        )

    def split(self, source: str, speed: float, angle: float) -> str:
        if source != self.source:
            return "unseen"
        k = _key(speed, angle)
        return "train" if k in self.train else "val" if k in self.val else "test"


def mixed_sources(provenances: dict[str, Sequence[Provenance]]) -> list[str]:
    """One line per row whose checkpoints were trained on different data sources (e.g. a 3D model
    trained on RANS fed a slice model trained on synthetic wakes: its planes then hold the other
    source's wake, measured on RANS at 8 points of benefit, docs/rans.md)."""
    out = []
    for name, ps in provenances.items():
        sources = {p.source: p.path for p in ps}
        if len(sources) > 1:
            shown = "; ".join(f"{Path(path).name} on {src}" for src, path in sources.items())
            out.append(
                f"row {name!r} combines checkpoints trained on different data ({shown}): pass a "
                "slice_ckpt trained on the same source"
            )
    return out


def combined_split(provenances: Iterable[Provenance], source: str, speed: float, angle: float) -> str:
    """The split of a condition for a group of checkpoints used together (a pipeline, or every
    checkpoint of a run): ``train`` if any trained on it, else ``val`` if any validated on it,
    else ``test`` if any shares the source, else ``unseen``. With no checkpoint: ``test``."""
    labels = {p.split(source, speed, angle) for p in provenances}
    for lab in ("train", "val", "test"):
        if lab in labels:
            return lab
    return "unseen" if labels else "test"


def condition_splits(
    provenances: Sequence[Provenance], source: str, speed: np.ndarray, angle: np.ndarray
) -> np.ndarray:
    """(N,) split label of every condition of a dataset for ``provenances`` together."""
    return np.array([combined_split(provenances, source, s, a) for s, a in zip(speed, angle)], dtype=object)


def select_split(splits: np.ndarray, which: str) -> np.ndarray:
    """Bool mask of the conditions in ``which`` (``test``: held out, test or unseen)."""
    if which not in CONDITION_SETS:
        raise ValueError(f"eval.conditions: expected one of {CONDITION_SETS}, got {which!r}")
    if which == "all":
        return np.ones(len(splits), bool)
    return np.isin(splits, HELD_OUT if which == "test" else (which,))


def describe(splits: np.ndarray) -> str:
    return ", ".join(f"{int((splits == s).sum())} {s}" for s in SPLITS if (splits == s).any())
