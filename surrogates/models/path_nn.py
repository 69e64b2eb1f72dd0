"""Current_NN and CFD_NN: feed-forward path approximators (the paper's reference rows).

A network maps (U, theta, start, goal) to a 130-waypoint trajectory in metres, trained to
imitate the exact planner on the ``current`` or the ``cfd`` field. Training data: per condition
of the training split, the benchmark's seeded starts plus extra random ones from the face
x = R-1, planned exactly and resampled to 130 points equally spaced in arc length.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

from ..atomic import atomic_path
from ..config import plain
from ..data.dataset import dataset_fingerprint
from ..networks.blocks import normalise_condition

N_WAYPOINTS = 130


def resample_path(points_m: np.ndarray, n: int = N_WAYPOINTS) -> np.ndarray:
    """(L, 3) polyline in metres -> (n, 3) points equally spaced in arc length (ends kept)."""
    p = np.asarray(points_m, float)
    if len(p) == 1:
        return np.repeat(p, n, axis=0)
    seg = np.sqrt((np.diff(p, axis=0) ** 2).sum(1))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, p[:, k]) for k in range(3)], axis=1)


def build_path_dataset(
    dataset_path: str | os.PathLike,
    planner: str,
    indices,
    extra_starts: int = 36,
    seed: int = 0,
    n_waypoints: int = N_WAYPOINTS,
) -> dict[str, np.ndarray]:
    """Exact-planner trajectories for conditions ``indices``: inputs and (n, 3) waypoints (m)."""
    from planning import condition_starts, current_field, plan, voxel_to_metres

    from ..data import load_dataset

    if planner not in ("current", "cfd"):
        raise ValueError(f"planner: expected 'current' or 'cfd', got {planner!r}")
    ds = load_dataset(dataset_path)
    R = ds.resolution
    face = np.argwhere(~ds.solid[R - 1])
    goal_m = voxel_to_metres(ds.goal_index, ds.origin_m, ds.voxel_m)
    speeds, angles, starts_m, ways = [], [], [], []
    rng = np.random.default_rng(seed)
    for i in indices:
        sp, an = float(ds.speed[i]), float(ds.angle[i])
        truth = ds.velocity[int(i)]
        field = truth if planner == "cfd" else current_field(truth, ds.solid)
        st = condition_starts(ds.solid, sp, an)
        if extra_starts:
            pick = rng.choice(len(face), size=extra_starts, replace=False)
            st = np.concatenate([st, np.column_stack([np.full(extra_starts, R - 1), face[pick]])])
        res = plan(field, ds.solid, ds.goal_index, st, ds.voxel_m)
        for s, p in zip(st, res.paths):
            speeds.append(sp)
            angles.append(an)
            starts_m.append(voxel_to_metres(s, ds.origin_m, ds.voxel_m))
            ways.append(resample_path(voxel_to_metres(p, ds.origin_m, ds.voxel_m), n_waypoints))
    ds.close()
    return {
        "speed": np.asarray(speeds, np.float32),
        "angle": np.asarray(angles, np.float32),
        "start_m": np.asarray(starts_m, np.float32),
        "goal_m": np.repeat(goal_m[None].astype(np.float32), len(speeds), 0),
        "waypoints_m": np.asarray(ways, np.float32),
    }


class PathDataModule(L.LightningDataModule):
    """Trajectories of one planner over the dataset's train/val split, cached as an .npz file."""

    def __init__(
        self,
        path: str,
        planner: str = "cfd",
        resolution: int = 32,
        extra_starts: int = 36,
        batch_size: int = 256,
        seed: int = 0,
        fractions=(0.8, 0.1, 0.1),
        cache_dir: str | None = None,
        max_conditions: int | None = None,
        build_if_missing: bool = True,
        split_file: str | None = None,
        **_: Any,
    ):
        super().__init__()
        self.save_hyperparameters(
            plain(
                {
                    "path": path,
                    "planner": planner,
                    "resolution": resolution,
                    "extra_starts": extra_starts,
                    "batch_size": batch_size,
                    "seed": seed,
                    "fractions": list(fractions),
                    "cache_dir": cache_dir,
                    "max_conditions": max_conditions,
                    "build_if_missing": build_if_missing,
                    "split_file": split_file,
                }
            )
        )
        self.tensors: dict[str, TensorDataset] = {}

    def _cache(self, split: str) -> Path:
        p = self.hparams
        root = Path(p.cache_dir) if p.cache_dir else Path(p.path).parent
        data_key = hashlib.sha1(dataset_fingerprint(p.path).encode()).hexdigest()[:8]
        name = f"{Path(p.path).stem}_paths_{p.planner}_{split}_x{p.extra_starts}_s{p.seed}_m{p.max_conditions}"
        if p.get("split_file"):  # a recorded split: the file's contents are part of the key
            name += "_f" + hashlib.sha1(Path(p.split_file).read_bytes()).hexdigest()[:8]
        return root / f"{name}_{data_key}.npz"

    def prepare_data(self) -> None:
        from ..data.build import ensure_synthetic
        from ..data.dataset import load_dataset

        p = self.hparams
        if p.build_if_missing and not p.get("split_file"):
            ensure_synthetic(p.path, p.resolution)
        ds = load_dataset(p.path)
        split = self.split_indices(ds.speed, ds.angle)
        ds.close()
        for name in ("train", "val"):
            idx = split[name]
            out = self._cache(name)
            if out.exists():
                continue
            data = build_path_dataset(p.path, p.planner, idx, p.extra_starts if name == "train" else 0, p.seed)
            with atomic_path(out, suffix=".npz") as tmp:
                np.savez(tmp, **data)

    def conditions_record(self) -> dict:
        """Conditions whose trajectories this run imitates (see ``datamodule.conditions_record``)."""
        from ..data.datamodule import conditions_record, datamodule_split
        from ..data.dataset import load_dataset

        ds = load_dataset(self.hparams.path)
        try:
            return conditions_record(
                ds.source, ds.resolution, ds.speed, ds.angle, datamodule_split(ds.speed, ds.angle, self.hparams)
            )
        finally:
            ds.close()

    def split_indices(self, speed, angle) -> dict:
        """{"train", "val", "test"} condition indices: the same rule as the field models'
        (:func:`surrogates.data.datamodule.datamodule_split`)."""
        from ..data.datamodule import datamodule_split

        split = datamodule_split(speed, angle, self.hparams)
        return {"train": split.train, "val": split.val, "test": split.test}

    def setup(self, stage: str | None = None) -> None:
        for name in ("train", "val"):
            with np.load(self._cache(name)) as z:
                self.tensors[name] = TensorDataset(
                    *(torch.from_numpy(z[k]) for k in ("speed", "angle", "start_m", "goal_m", "waypoints_m"))
                )

    def train_dataloader(self):
        return DataLoader(
            self.tensors["train"],
            batch_size=self.hparams.batch_size,
            shuffle=True,
            generator=torch.Generator().manual_seed(self.hparams.seed),
        )

    def val_dataloader(self):
        return DataLoader(self.tensors["val"], batch_size=self.hparams.batch_size)


class PathNet(nn.Module):
    """MLP: normalised (U, theta, start, goal) -> n waypoints (m), as residuals from the
    straight line start -> goal, so the ends are right before any training."""

    def __init__(self, n_waypoints: int = N_WAYPOINTS, hidden: int = 256, layers: int = 3, domain_m: float = 155.0):
        super().__init__()
        self.n, self.scale = n_waypoints, domain_m / 2
        mods, d = [], 4 + 6
        for _ in range(layers):
            mods += [nn.Linear(d, hidden), nn.SiLU()]
            d = hidden
        mods.append(nn.Linear(d, 3 * n_waypoints))
        self.net = nn.Sequential(*mods)
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)
        self.register_buffer("t", torch.linspace(0, 1, n_waypoints).view(1, -1, 1))

    def forward(self, speed, angle, start_m, goal_m) -> torch.Tensor:
        x = torch.cat([normalise_condition(speed, angle), start_m / self.scale, goal_m / self.scale], 1)
        line = start_m[:, None] + self.t * (goal_m - start_m)[:, None]
        bump = torch.sin(torch.pi * self.t)  # zero at both ends: start and goal stay fixed
        return line + bump * self.net(x).view(-1, self.n, 3) * self.scale


class PathNNModule(L.LightningModule):
    def __init__(
        self,
        planner: str = "cfd",
        n_waypoints: int = N_WAYPOINTS,
        hidden: int = 256,
        layers: int = 3,
        lr: float = 1e-3,
        domain_m: float = 155.0,
        name: str | None = None,
        **_: Any,
    ):
        super().__init__()
        self.save_hyperparameters(
            plain(
                {
                    "planner": planner,
                    "n_waypoints": n_waypoints,
                    "hidden": hidden,
                    "layers": layers,
                    "lr": lr,
                    "domain_m": domain_m,
                    "name": name or f"{planner}_nn",
                }
            )
        )
        self.net = PathNet(n_waypoints, hidden, layers, domain_m)

    def forward(self, speed, angle, start_m, goal_m):
        return self.net(speed, angle, start_m, goal_m)

    def _loss(self, batch):
        sp, an, st, gl, wp = batch
        return F.mse_loss(self(sp, an, st, gl), wp)  # m^2

    def training_step(self, batch, batch_idx):
        loss = self._loss(batch)
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"{self.hparams.name}: imitation loss is {loss.item()} at step {self.global_step}; stopping"
            )
        self.log("train/imitation_mse_m2", loss, prog_bar=True, batch_size=batch[0].shape[0])
        return loss

    def validation_step(self, batch, batch_idx):
        self.log("val/imitation_mse_m2", self._loss(batch), prog_bar=True, batch_size=batch[0].shape[0], sync_dist=True)

    def configure_optimizers(self):
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["module_class"] = type(self).__name__  # conditions and run config: callbacks.Provenance
