"""Load checkpoints without unpickling arbitrary objects.

``torch.load(weights_only=True)`` admits only tensors and plain containers; the module class is
chosen from a fixed table by name, and its networks are rebuilt from the checkpoint's own
hyperparameters through :func:`surrogates.config.instantiate_safe` (our classes only).
"""

from __future__ import annotations

import os
from pathlib import Path

import torch


from ..models.registry import KIND_LABELS, module_classes


class CheckpointError(ValueError):
    pass


# Tensors a checkpoint may unpack to (bytes): the largest shipped one holds 18 MB; a 1000:1
# deflated zip entry could otherwise ask for gigabytes before anything is checked.
MAX_CHECKPOINT_BYTES = int(os.environ.get("WAKEPLAN_MAX_CHECKPOINT_BYTES", 2 * 1024**3))


def check_unpacked_size(path: Path, budget: int | None = None) -> int:
    """The bytes a torch zip checkpoint unpacks to, read from its directory before any entry is
    inflated; CheckpointError when over ``budget`` (WAKEPLAN_MAX_CHECKPOINT_BYTES)."""
    import zipfile

    budget = MAX_CHECKPOINT_BYTES if budget is None else budget
    if not zipfile.is_zipfile(path):
        return path.stat().st_size  # a legacy (non-zip) file: torch reads it as it is stored
    try:
        with zipfile.ZipFile(path) as zf:
            total = sum(i.file_size for i in zf.infolist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint archive ({exc})") from exc
    if total > budget:
        raise CheckpointError(
            f"{path}: unpacks to {total / 1024**3:.1f} GiB, over the {budget / 1024**3:.1f} GiB budget "
            "(WAKEPLAN_MAX_CHECKPOINT_BYTES); refused before loading"
        )
    return total


def read_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    check_unpacked_size(path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # the unpickler refuses anything but tensors and containers
        raise CheckpointError(f"{path}: not loadable with weights_only=True ({type(exc).__name__}: {exc})") from exc


def check_kind(path, got: str, expect: str | tuple[str, ...], role: str = "") -> None:
    """Raise a CheckpointError naming the file, its role and both kinds unless ``got`` is expected."""
    want = (expect,) if isinstance(expect, str) else tuple(expect)
    if got not in want:
        raise CheckpointError(
            f"{path}{f' (given as {role})' if role else ''}: a {KIND_LABELS.get(got, got)} checkpoint, "
            f"expected a {' or '.join(KIND_LABELS.get(w, w) for w in want)}"
        )


def load_module(path: str | Path, eval_mode: bool = True, expect: str | tuple[str, ...] | None = None, role: str = ""):
    """Rebuild a LightningModule from a checkpoint alone (hyperparameters + weights, strict).

    ``expect``: the module class name(s) this caller can use; another kind is refused with an
    error naming the file, the role (e.g. ``fid_encoder``) and both kinds.
    """
    return module_from_checkpoint(read_checkpoint(path), path, eval_mode, expect, role)


AVERAGED, RAW = "ema.module.", "generator."


def full_state_dict(ckpt: dict) -> dict:
    """The checkpoint's weights as the module holds them. A file exported with
    ``averaged_only`` stores the averaged generator once (``ema.module.*``): the raw generator's
    weights (``generator.*``, used by nothing after training) are rebuilt as a copy of it."""
    sd = ckpt.get("state_dict")
    if not ckpt.get("averaged_only") or not isinstance(sd, dict):
        return sd
    full = dict(sd)
    for k, v in sd.items():
        if k.startswith(AVERAGED):
            full.setdefault(RAW + k[len(AVERAGED) :], v)
    return full


def averaged_only_state_dict(state_dict: dict) -> dict:
    """``state_dict`` without the raw generator's weights that the averaged copy also holds."""
    averaged = {k[len(AVERAGED) :] for k in state_dict if k.startswith(AVERAGED)}
    if not averaged:
        raise CheckpointError(
            "--averaged-only: the checkpoint has no averaged generator (ema.module.*); export it without the flag"
        )
    return {k: v for k, v in state_dict.items() if not (k.startswith(RAW) and k[len(RAW) :] in averaged)}


def check_declared_size(cls, hp: dict, ckpt: dict, path) -> None:
    """Build the network the hyperparameters declare on the meta device (no memory) and refuse it
    before the real build when it is over the budget or larger than the weights stored: a file's
    hyperparameters could otherwise ask for a 40 GB model."""
    import warnings

    try:
        with warnings.catch_warnings(), torch.device("meta"):
            warnings.simplefilter("ignore")
            probe = cls(**hp)
    except (TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: hyper_parameters do not rebuild a {cls.__name__} ({err})") from err
    except Exception:  # a constructor that needs real tensors: no dry run; the stored sizes still bound the load
        return
    declared = sum(t.numel() * t.element_size() for t in probe.state_dict().values())
    stored = sum(t.numel() * t.element_size() for t in (full_state_dict(ckpt) or {}).values() if hasattr(t, "numel"))
    if declared > MAX_CHECKPOINT_BYTES or declared > 2 * stored + 1024**2:
        raise CheckpointError(
            f"{path}: hyper_parameters declare a {cls.__name__} of {declared / 1024**2:,.0f} MiB, but the file stores "
            f"{stored / 1024**2:,.1f} MiB of weights (budget "
            f"{MAX_CHECKPOINT_BYTES / 1024**3:.1f} GiB); refused before building it"
        )


def module_from_checkpoint(
    ckpt: dict, path: str | Path, eval_mode: bool = True, expect: str | tuple[str, ...] | None = None, role: str = ""
):
    """:func:`load_module` for a checkpoint dict already read from ``path`` (named in errors)."""
    name = ckpt.get("module_class")
    table = module_classes()
    if name not in table:
        raise CheckpointError(f"{path}: key 'module_class': expected one of {sorted(table)}, got {name!r}")
    if expect is not None:
        check_kind(path, name, expect, role)
    hp = ckpt.get("hyper_parameters")
    if not isinstance(hp, dict):
        raise CheckpointError(f"{path}: key 'hyper_parameters' missing")
    from ..config import UnsafeConfigError, check_tree

    try:
        check_tree(hp, "hyper_parameters")  # the whole tree, before anything is instantiated
    except UnsafeConfigError as err:
        raise CheckpointError(f"{path}: {err}") from None
    check_declared_size(table[name], hp, ckpt, path)
    try:
        module = table[name](**hp)
    except (TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: hyper_parameters do not rebuild a {name} ({err})") from err
    if not isinstance(ckpt.get("state_dict"), dict):
        raise CheckpointError(f"{path}: key 'state_dict' missing")
    try:
        module.load_state_dict(full_state_dict(ckpt), strict=True)
    except RuntimeError as err:
        raise CheckpointError(
            f"{path}: weights do not fit the {name} its hyper_parameters describe ({str(err).splitlines()[0]})"
        ) from None
    if eval_mode:
        module.eval()
    return module


def _check_conditions_record(path, rec: dict) -> None:
    """A stored record must be what evaluation reads: a source string and (speed, angle) pairs."""
    if not isinstance(rec.get("source"), str):
        raise CheckpointError(
            f"{path}: conditions.source: expected a dataset source string, got {type(rec.get('source')).__name__}"
        )
    for key in ("train", "val", "test"):
        pairs = rec.get(key, [])
        ok = isinstance(pairs, (list, tuple)) and all(
            isinstance(p, (list, tuple))
            and len(p) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
            for p in pairs
        )
        if not ok:
            raise CheckpointError(f"{path}: conditions.{key}: expected a list of (speed m/s, angle deg) number pairs")


def checkpoint_conditions(path: str | Path, ckpt: dict | None = None) -> dict:
    """The conditions record of a checkpoint: ``{"source", "resolution", "train", "val", "test"}``
    with (speed m/s, angle deg) pairs. Checkpoints written before records existed are answered by
    re-running their datamodule's split on the dataset file their hyperparameters name; if that
    file is gone the error says so, since guessing would label training conditions as held out."""
    ckpt = ckpt if ckpt is not None else read_checkpoint(path)
    rec = ckpt.get("conditions")
    if isinstance(rec, dict) and {"source", "train", "val"} <= set(rec):
        _check_conditions_record(path, rec)
        return rec
    dm = ckpt.get("datamodule_hyper_parameters")
    if not isinstance(dm, dict) or "path" not in dm:
        raise CheckpointError(
            f"{path}: no 'conditions' record and no 'datamodule_hyper_parameters' to rebuild "
            "it; re-export it with python -m surrogates.checkpoints export"
        )
    from ..data import load_dataset
    from ..data.datamodule import conditions_record, datamodule_split

    try:
        ds = load_dataset(dm["path"])
    except (FileNotFoundError, OSError) as err:
        raise CheckpointError(
            f"{path}: no 'conditions' record, and its training data {dm['path']!r} cannot be read to rebuild it ({err})"
        ) from err
    try:
        return conditions_record(ds.source, ds.resolution, ds.speed, ds.angle, datamodule_split(ds.speed, ds.angle, dm))
    finally:
        ds.close()
