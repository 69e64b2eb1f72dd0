"""What an evaluation scores: the checkpoint rows, the conditions, the shard, the options."""

from __future__ import annotations

import glob
from pathlib import Path
from typing import Callable

import numpy as np
from omegaconf import ListConfig

from surrogates.inference.settings import InferenceSettings
from evaluation.score.sources import CheckpointSource


def _as_list(x) -> list[str]:
    if x is None:
        return []
    if isinstance(x, (list, tuple, ListConfig)):
        return [str(v) for v in x]
    return [s for s in str(x).split(",") if s]


def checkpoint_sources(
    ckpt,
    slice_ckpt: str | None,
    inference: InferenceSettings | Callable = InferenceSettings(),
    default_slice: str | None = None,
) -> list[CheckpointSource]:
    """3D checkpoints from paths or globs, each paired with a slice model: ``slice_ckpt`` when
    given, else the checkpoint's own (its inference.json), else ``default_slice``. ``inference``
    is the settings of every row, or a function of the row's own run settings (None when it has
    none) giving them. Names from the checkpoint's model name, made unique with the file stem
    when needed."""
    from surrogates.checkpoints.loading import read_checkpoint
    from surrogates.checkpoints.run_settings import read_run_settings

    paths: list[str] = []
    for pat in _as_list(ckpt):
        hits = sorted(glob.glob(pat))
        if not hits:
            raise FileNotFoundError(f"ckpt: {pat!r} matches no checkpoint file")
        paths += [h for h in hits if h not in paths]
    own = {p: read_run_settings(p) for p in paths}
    slices = {
        p: slice_ckpt or (own[p].slice_ckpt if own[p] and own[p].slice_ckpt else None) or default_slice for p in paths
    }
    for p in paths:
        if slices[p] is None or not Path(slices[p]).is_file():
            raise FileNotFoundError(
                f"slice_ckpt: {slices[p]} not found (for {p}); train it with python train.py model=slice2d"
            )
    from surrogates.names import check_name

    names = []
    for p in paths:
        hp = read_checkpoint(p).get("hyper_parameters", {})
        where = f"{p}: hyper_parameters.name" if "name" in hp else f"{p}: its folder name (no hyper_parameters.name)"
        names.append(check_name(hp.get("name", Path(p).parent.name), where))
    # unique names that do not depend on which other checkpoints are evaluated alongside: the
    # model name alone when it is unique, else with the file stem, and with the run folder
    # (outputs/train/<model>/<time>/checkpoints/<stem>.ckpt) when one model has several runs
    runs = {n: {Path(p).resolve().parent.parent for p, m in zip(paths, names) if m == n} for n in set(names)}
    full = []
    for p, n in zip(paths, names):
        stems = [Path(q).stem for q, m in zip(paths, names) if m == n]
        if names.count(n) == 1:
            full.append(n)
        elif len(runs[n]) == 1 and stems.count(Path(p).stem) == 1:
            full.append(f"{n}_{Path(p).stem}")
        elif len(runs[n]) == 1:
            # shipped files side by side (checkpoints/<folder>/model.ckpt): the folder tells them apart
            folder = Path(p).resolve().parent.name
            full.append(folder if folder.startswith(n) else f"{n}_{folder}")
        else:
            full.append(f"{n}_{Path(p).resolve().parent.parent.name}_{Path(p).stem}")
    return [
        CheckpointSource(
            check_name(n, f"{p}: row name"),
            str(slices[p]),
            p,
            inference(own[p]) if callable(inference) else inference,
            settings_from=_settings_from(own[p], slice_ckpt),
        )
        for n, p in zip(full, paths)
    ]


def _settings_from(own, slice_ckpt) -> str:
    """Where a row's slice model and settings came from, for the report."""
    if own is None:
        return "config"
    return "inference.json" + (" (slice_ckpt given)" if slice_ckpt else "")


def select_conditions(speed: np.ndarray, angle: np.ndarray, speeds: str | None, angles: str | None) -> np.ndarray:
    """Indices whose speed and angle lie on the given LO:HI:STEP lattices (None: all)."""
    from surrogates.data.ranges import parse_range

    keep = np.ones(len(speed), bool)
    if speeds:
        keep &= np.isclose(speed[:, None], parse_range(speeds, "eval.speeds")[None, :], atol=1e-4).any(1)
    if angles:
        keep &= np.isclose(angle[:, None], parse_range(angles, "eval.angles")[None, :], atol=1e-4).any(1)
    if not keep.any():
        raise ValueError(f"eval.speeds={speeds!r}, eval.angles={angles!r}: no condition of the dataset matches")
    return np.flatnonzero(keep)


def parse_shard(shard: str | None, n: int) -> slice | None:
    if not shard:
        return None
    try:
        i, k = (int(v) for v in str(shard).split("/"))
        assert 0 <= i < k
    except Exception:
        raise ValueError(f"eval.shard: expected 'i/n' with 0 <= i < n, got {shard!r}") from None
    return slice(i, None, k)


def resolve_device(device) -> str:
    """``eval.device``: cpu, cuda, cuda:N or auto (a GPU when one is visible, else the CPU)."""
    import torch

    d = str(device)
    if d == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if d == "cpu":
        return d
    if d == "cuda" or (d.startswith("cuda:") and d[5:].isdigit()):
        if not torch.cuda.is_available():
            raise ValueError(
                f"eval.device={d}: no CUDA device is visible here (torch.cuda.is_available() is "
                "False); use eval.device=cpu or auto"
            )
        if d != "cuda" and int(d[5:]) >= torch.cuda.device_count():
            raise ValueError(f"eval.device={d}: only {torch.cuda.device_count()} CUDA device(s) visible")
        return d
    raise ValueError(f"eval.device={d!r}: expected cpu, cuda, cuda:N or auto")


def provenances(sources) -> dict[str, list]:
    """{planner name: the Provenance of every checkpoint it uses} for the checkpoint rows."""
    from evaluation.score.conditions import Provenance

    cache: dict[str, Provenance] = {}
    get = lambda p: cache.setdefault(str(p), Provenance.of(p))  # noqa: E731
    out = {}
    for s in sources:
        files = s.checkpoint_files()  # an ensemble's: every member's conditions count
        if files:
            out[s.name] = [get(p) for p in files]
    return out
