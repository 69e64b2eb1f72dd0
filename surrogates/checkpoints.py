"""Load checkpoints without unpickling arbitrary objects.

``torch.load(weights_only=True)`` admits only tensors and plain containers; the module class is
chosen from a fixed table by name, and its networks are rebuilt from the checkpoint's own
hyperparameters through :func:`surrogates.config.instantiate_safe` (our classes only).
"""

from __future__ import annotations

from pathlib import Path

import torch


def module_classes() -> dict:
    from .modules import SliceGAN, VolumeGAN

    table = {"SliceGAN": SliceGAN, "VolumeGAN": VolumeGAN}
    from .fid_encoder import FIDEncoderModule
    from .path_nn import PathNNModule

    table["FIDEncoderModule"] = FIDEncoderModule
    table["PathNNModule"] = PathNNModule
    return table


class CheckpointError(ValueError):
    pass


def read_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # the unpickler refuses anything but tensors and containers
        raise CheckpointError(f"{path}: not loadable with weights_only=True ({type(exc).__name__}: {exc})") from exc


KIND_LABELS = {
    "SliceGAN": "slice model (python train.py model=slice2d)",
    "VolumeGAN": "3D generator (python train.py model=patchgan or model=gan2d3d_sa)",
    "FIDEncoderModule": "FID encoder (python train.py model=fid_encoder)",
    "PathNNModule": "path approximator (python train.py experiment=path_nn)",
}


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
    ckpt = read_checkpoint(path)
    name = ckpt.get("module_class")
    table = module_classes()
    if name not in table:
        raise CheckpointError(f"{path}: key 'module_class': expected one of {sorted(table)}, got {name!r}")
    if expect is not None:
        check_kind(path, name, expect, role)
    hp = ckpt.get("hyper_parameters")
    if not isinstance(hp, dict):
        raise CheckpointError(f"{path}: key 'hyper_parameters' missing")
    module = table[name](**hp)
    module.load_state_dict(ckpt["state_dict"], strict=True)
    if eval_mode:
        module.eval()
    return module


def export_weights(src: str | Path, dst: str | Path) -> Path:
    """Write a weights-only copy of a training checkpoint (no optimiser or loop state).

    Keeps the module class, hyperparameters, state_dict and the counters a model card quotes.
    """
    ckpt = read_checkpoint(src)
    keys = ("module_class", "hyper_parameters", "datamodule_hyper_parameters", "state_dict", "epoch", "global_step", "batches_seen", "perceptual_active", "conditions", "run_config")
    keep = {k: ckpt[k] for k in keys if k in ckpt}
    if "conditions" not in keep and "datamodule_hyper_parameters" in keep:
        keep["conditions"] = checkpoint_conditions(src, ckpt)
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".tmp", dir=dst.parent)
    os.close(fd)
    try:
        torch.save(keep, tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a shipped file is for everyone to read
        os.replace(tmp, dst)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return dst


def attach_provenance(module, checkpoint: dict) -> None:
    """Record in ``checkpoint`` the conditions its run trains and validates on (from the
    datamodule's ``conditions_record``) and the run's resolved config when ``train()`` gave one."""
    trainer = getattr(module, "_trainer", None)
    dm = getattr(trainer, "datamodule", None) if trainer is not None else None
    record = getattr(dm, "conditions_record", None)
    if callable(record):
        checkpoint["conditions"] = record()
    cfg = getattr(module, "run_config", None)
    if cfg is not None:
        checkpoint["run_config"] = cfg


def checkpoint_conditions(path: str | Path, ckpt: dict | None = None) -> dict:
    """The conditions record of a checkpoint: ``{"source", "resolution", "train", "val", "test"}``
    with (speed m/s, angle deg) pairs. Checkpoints written before records existed are answered by
    re-running their datamodule's split on the dataset file their hyperparameters name; if that
    file is gone the error says so, since guessing would label training conditions as held out."""
    ckpt = ckpt if ckpt is not None else read_checkpoint(path)
    rec = ckpt.get("conditions")
    if isinstance(rec, dict) and {"source", "train", "val"} <= set(rec):
        return rec
    dm = ckpt.get("datamodule_hyper_parameters")
    if not isinstance(dm, dict) or "path" not in dm:
        raise CheckpointError(f"{path}: no 'conditions' record and no 'datamodule_hyper_parameters' to rebuild it; re-export it with python -m surrogates.checkpoints export")
    from .data import load_dataset
    from .data.datamodule import Split, conditions_record, datamodule_split

    try:
        ds = load_dataset(dm["path"])
    except (FileNotFoundError, OSError) as err:
        raise CheckpointError(f"{path}: no 'conditions' record, and its training data {dm['path']!r} cannot be read to rebuild it ({err})") from err
    try:
        if "planner" in dm:  # a path approximator's split rule
            from .path_nn import PathDataModule

            idx = PathDataModule(**dm).split_indices(ds.speed, ds.angle)
            split = Split(idx["train"], idx["val"], idx["test"])
        else:
            split = datamodule_split(ds.speed, ds.angle, dm)
        return conditions_record(ds.source, ds.resolution, ds.speed, ds.angle, split)
    finally:
        ds.close()


def main(argv=None) -> int:
    """``python -m surrogates.checkpoints export RUN_CKPT --to checkpoints/<model>/model.ckpt``."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m surrogates.checkpoints", description="Ship a training checkpoint: a weights-only copy plus MODEL_CARD.md beside it.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="weights-only copy of a run's checkpoint with its model card")
    ex.add_argument("ckpt", help="a checkpoint under outputs/train/<model>/<time>/checkpoints/")
    ex.add_argument("--to", required=True, help="destination file, e.g. checkpoints/patchgan/model.ckpt")
    ex.add_argument("--metrics", default=None, help="the run's csv/version_0/metrics.csv (found beside the run when omitted)")
    ex.add_argument("--wall-seconds", type=float, default=None)
    ex.add_argument("--weakness", action="append", default=[])
    a = ap.parse_args(argv)
    from .model_card import find_metrics, write_card

    dst = Path(a.to)
    metrics = Path(a.metrics) if a.metrics else find_metrics(Path(a.ckpt))
    print(write_card(Path(a.ckpt), dst.parent, metrics, a.wall_seconds, a.weakness, filename=dst.name))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
