"""Torch dataset and LightningDataModule over a wakeplan dataset file.

Batches are dicts:
    volume      (B, 1, R, R, R) float32, v / U (the freestream is about 1)
    horizontal  (B, 1, R, R)    plane z = 0 of ``volume`` (x, y)
    vertical    (B, 1, R, R)    plane y = 0 of ``volume`` (x, z)
    speed       (B,) m/s;  angle (B,) deg (negative for a mirrored, port-side case);  index (B,)
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from .build import ensure_synthetic
from .dataset import load_dataset
from .slices import axis_slices
from .split_file import read_split_file, split_record


@dataclass(frozen=True)
class Split:
    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def split_conditions(
    speed: np.ndarray,
    angle: np.ndarray,
    fractions: Sequence[float] = (0.8, 0.1, 0.1),
    seed: int = 0,
    holdout_speed: Sequence[float] | None = None,
    holdout_angle: Sequence[float] | None = None,
) -> Split:
    """Seeded split of condition indices into train/val/test.

    With ``holdout_speed=(lo, hi)`` or ``holdout_angle=(lo, hi)`` (inclusive, m/s or deg), every
    condition in that range goes to test, for generalisation tests; val is then drawn at random
    from the rest with the val fraction of the whole.
    """
    n = len(speed)
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    if holdout_speed is None and holdout_angle is None:
        fr = np.asarray(fractions, float)
        if fr.shape != (3,) or (fr < 0).any() or abs(fr.sum() - 1) > 1e-6:
            raise ValueError(f"split fractions: expected 3 non-negative values summing to 1, got {list(fractions)}")
        n_val = int(round(fr[1] * n))
        n_test = int(round(fr[2] * n))
        if n >= 3 and fr[1] > 0:
            n_val = max(n_val, 1)
        if n >= 3 and fr[2] > 0:
            n_test = max(n_test, 1)
        val, test, train = order[:n_val], order[n_val : n_val + n_test], order[n_val + n_test :]
    else:
        held = np.zeros(n, bool)
        if holdout_speed is not None:
            lo, hi = holdout_speed
            held |= (speed >= lo - 1e-6) & (speed <= hi + 1e-6)
        if holdout_angle is not None:
            lo, hi = holdout_angle
            held |= (angle >= lo - 1e-6) & (angle <= hi + 1e-6)
        if held.all() or not held.any():
            raise ValueError(f"holdout: range must hold out some but not all of the {n} conditions")
        test = order[held[order]]
        rest = order[~held[order]]
        n_val = max(1, int(round(fractions[1] * n))) if len(rest) > 1 else 0
        val, train = rest[:n_val], rest[n_val:]
    return Split(np.sort(train), np.sort(val), np.sort(test))


def datamodule_split(speed: np.ndarray, angle: np.ndarray, hparams) -> Split:
    """The split a :class:`WakeDataModule` with these hyperparameters uses (``max_conditions``
    thins every split evenly, for quick CPU runs on a big file)."""
    get = hparams.get if hasattr(hparams, "get") else lambda k, d=None: getattr(hparams, k, d)
    if get("split_file"):
        return Split(*read_split_file(get("split_file"), speed, angle))
    split = split_conditions(
        speed, angle, get("fractions", (0.8, 0.1, 0.1)), get("seed", 0), get("holdout_speed"), get("holdout_angle")
    )
    mc = get("max_conditions")
    if mc:
        frac = min(1.0, mc / len(speed))
        pick = lambda a: a[:: max(1, int(round(1 / frac)))] if len(a) else a  # noqa: E731
        split = Split(pick(split.train), pick(split.val), pick(split.test))
    return split


def conditions_record(source: str, resolution: int, speed: np.ndarray, angle: np.ndarray, split: Split) -> dict:
    """Plain-container record of a run's conditions: ``{"source", "resolution", "train": [[U m/s,
    theta deg], ...], "val": [...], "test": [...]}`` (loads with ``weights_only=True``)."""
    return {"source": str(source), "resolution": int(resolution), **split_record(speed, angle, split)}


def balanced_by_heading(idx: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``idx`` with each condition repeated round(n_max / n_heading) times, where n_heading counts
    the entries of ``idx`` at its heading (``angle`` (N,) deg, indexed by ``idx``) and n_max is
    the largest such count: a heading with few training conditions is not seen less often."""
    idx = np.asarray(idx, int)
    if not idx.size:
        return idx
    _, inverse, counts = np.unique(np.round(np.asarray(angle, float)[idx], 6), return_inverse=True, return_counts=True)
    repeats = np.rint(counts.max() / counts).astype(int)[inverse]
    return np.repeat(idx, repeats)


class WakeVolumes(Dataset):
    """Samples of a dataset file, normalised by U, with optional port/starboard mirroring.

    Mirroring flips the y axis and negates the heading angle (a port-side case), as WAKESET's own
    augmentation does; it needs a port/starboard-symmetric hull mask, which is checked.
    """

    def __init__(self, path: str | Path, indices: Sequence[int], mirror: bool = False):
        self.path = str(path)
        self.data = load_dataset(path)
        self.indices = np.asarray(indices, int)
        self.mirror = bool(mirror)
        if self.mirror and not np.array_equal(self.data.solid, self.data.solid[:, ::-1, :]):
            raise ValueError(f"{path}: key 'solid': mirror augmentation needs a port/starboard-symmetric hull mask")

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, k: int) -> dict:
        i = int(self.indices[k])
        u = float(self.data.speed[i])
        vol = self.data.velocity[i] / u
        angle = float(self.data.angle[i])
        # torch's RNG, so Lightning's seed_everything and per-worker seeding make it reproducible.
        if self.mirror and bool(torch.rand(()) < 0.5):
            vol = vol[:, ::-1, :]
            angle = -angle
        vol = torch.from_numpy(np.ascontiguousarray(vol, dtype=np.float32))[None]
        h, v = axis_slices(vol)
        return {
            "volume": vol,
            "horizontal": h.contiguous(),
            "vertical": v.contiguous(),
            "speed": torch.tensor(u, dtype=torch.float32),
            "angle": torch.tensor(angle, dtype=torch.float32),
            "index": torch.tensor(i),
        }


class WakeDataModule(L.LightningDataModule):
    """Condition-split data for the surrogates; builds the synthetic file when missing.

    ``split_file``: a recorded split (:mod:`surrogates.data.split_file`) in place of
    ``fractions``/``seed``/``holdout_*``.

    ``build_speeds`` / ``build_angles`` (inclusive LO:HI:STEP) say which conditions a missing file
    is built with; the default is the paper's 550. ``max_conditions`` thins every split evenly.

    ``bootstrap``: bagging. An integer seeds a bootstrap resample of the training conditions (as
    many draws as conditions, with replacement: about 63 % of them, some several times) that the
    run trains on; validation and test are unchanged, and the checkpoint records the whole
    training split as seen, so no condition it could have drawn counts as held out.

    ``balance_headings``: repeat the training conditions of headings that have fewer of them
    (:func:`balanced_by_heading`), so each heading is drawn about equally often per epoch.
    """

    def __init__(
        self,
        path: str = "data/synthetic_64.h5",
        resolution: int = 64,
        batch_size: int = 4,
        num_workers: int | str = 0,
        pin_memory: bool | None = None,
        fractions: Sequence[float] = (0.8, 0.1, 0.1),
        seed: int = 0,
        holdout_speed: Sequence[float] | None = None,
        holdout_angle: Sequence[float] | None = None,
        mirror: bool = False,
        build_if_missing: bool = True,
        build_speeds: str = "0.1:5.0:0.1",
        build_angles: str = "0:50:5",
        max_conditions: int | None = None,
        split_file: str | None = None,
        bootstrap: int | None = None,
        balance_headings: bool = False,
    ):
        super().__init__()
        # plain lists, not Hydra's ListConfig, so checkpoints load with weights_only=True
        fractions = [float(f) for f in fractions]
        holdout_speed = None if holdout_speed is None else [float(v) for v in holdout_speed]
        holdout_angle = None if holdout_angle is None else [float(v) for v in holdout_angle]
        self.save_hyperparameters()
        self.split: Split | None = None

    def prepare_data(self) -> None:
        if self.hparams.build_if_missing:
            p = self.hparams
            ensure_synthetic(p.path, p.resolution, speeds=p.build_speeds, angles=p.build_angles)

    def setup(self, stage: str | None = None) -> None:
        if self.split is not None:
            return
        p = self.hparams
        if not Path(p.path).exists():
            raise FileNotFoundError(f"{p.path}: dataset file not found (set data.build_if_missing=true to build it)")
        ds = load_dataset(p.path)
        if ds.resolution != p.resolution:
            raise ValueError(f"{p.path}: attrs/resolution is {ds.resolution}, expected data.resolution={p.resolution}")
        speed, angle = ds.speed, ds.angle
        self.solid = ds.solid
        self.source = ds.source
        ds.close()
        self.speed, self.angle = speed, angle
        self.split = datamodule_split(speed, angle, p)

    def conditions_record(self) -> dict:
        """The (source, speed, angle) conditions this run trains and validates on (saved in
        every checkpoint, so evaluation knows which conditions a checkpoint has seen)."""
        self.setup()
        return conditions_record(self.source, self.hparams.resolution, self.speed, self.angle, self.split)

    def _loader(self, idx, shuffle: bool, mirror: bool = False) -> DataLoader:
        p = self.hparams
        workers = p.num_workers
        if workers == "auto":  # loader workers pay off only when a GPU does the maths
            workers = min(4, os.cpu_count() or 1) if torch.cuda.is_available() else 0
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ValueError(f"data.num_workers={p.num_workers!r}: expected a whole number >= 0 or auto")
        return DataLoader(
            WakeVolumes(p.path, idx, mirror=mirror),
            batch_size=p.batch_size,
            shuffle=shuffle,
            num_workers=workers,
            persistent_workers=workers > 0,
            pin_memory=bool(torch.cuda.is_available()) if p.get("pin_memory") is None else bool(p.pin_memory),
            generator=torch.Generator().manual_seed(p.seed) if shuffle else None,
        )

    def training_indices(self) -> np.ndarray:
        """The training conditions' indices a run draws from: the split's, or its bootstrap
        resample; with ``balance_headings`` each condition repeated so every heading is drawn
        about as often as the most frequent one."""
        self.setup()
        idx = np.asarray(self.split.train)
        b = self.hparams.get("bootstrap")
        if b is not None:
            if isinstance(b, bool) or not isinstance(b, int):
                raise ValueError(f"data.bootstrap={b!r}: expected an integer seed or null")
            idx = np.sort(np.random.default_rng(b).choice(idx, size=len(idx), replace=True))
        if self.hparams.get("balance_headings"):
            idx = balanced_by_heading(idx, np.asarray(self.angle))
        return idx

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.training_indices(), True, mirror=self.hparams.mirror)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.split.val, False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.split.test, False)
