"""Shipping a checkpoint: a weights-only copy with its model card beside it, all or nothing
(``python -m surrogates.checkpoints export``)."""

from __future__ import annotations

import errno
from pathlib import Path

import torch

from .loading import (
    CheckpointError,
    averaged_only_state_dict,
    checkpoint_conditions,
    full_state_dict,
    load_module,
    module_from_checkpoint,
    read_checkpoint,
)


EXPORT_KEYS = (
    "module_class",
    "hyper_parameters",
    "datamodule_hyper_parameters",
    "state_dict",
    "averaged_only",
    "epoch",
    "global_step",
    "batches_seen",
    "perceptual_active",
    "conditions",
    "run_config",
    "warm_start",
    "hardware",
)


def export_checkpoint(
    src: str | Path,
    dst: str | Path,
    metrics_csv: Path | None = None,
    wall_seconds: float | None = None,
    weaknesses: list[str] | tuple = (),
    force: bool = False,
    averaged_only: bool = False,
) -> tuple[Path, Path]:
    """Ship ``src`` as ``dst`` (weights only: no optimiser or loop state) with its model card.

    All or nothing: the new weights are written and rebuilt under a temporary name, the card is
    rendered from them, and only then are weights and card renamed into place, weights first;
    if the card's rename fails the old weights are put back. Any failure before leaves the old
    pair and the folder as they were (a folder this call created is removed again). Replacing an
    existing ``dst`` needs ``force``. The card is ``MODEL_CARD.md`` for ``model.ckpt`` and
    ``<stem>.MODEL_CARD.md`` otherwise, and quotes the file name and its sha256.
    ``averaged_only``: store the averaged generator alone (half the file of a generator with a
    weight average); it loads as before, the raw generator a copy of the averaged one.
    """
    import hashlib
    import os

    from ..atomic import remove_stale, temporary_file, user_mode
    from .card import card_name, card_text

    src, dst = Path(src), Path(dst)
    if dst.suffix != ".ckpt":
        raise CheckpointError(
            f"--to {dst}: expected a file name ending in .ckpt (e.g. checkpoints/patchgan/model.ckpt)"
        )
    if dst.resolve() == src.resolve():
        raise CheckpointError(f"--to {dst}: the destination is the source file")
    ckpt = read_checkpoint(src)
    rebuilt = module_from_checkpoint(ckpt, src)  # a source that would not rebuild (or would run code) stops here
    card = dst.with_name(card_name(dst))
    if dst.exists() and not force:
        raise FileExistsError(f"--to {dst}: already exists (with {card.name}); pass --force to replace both")
    keep = {k: ckpt[k] for k in EXPORT_KEYS if k in ckpt}
    own = rebuilt.state_dict().keys()  # what the model holds: weights it dropped on load are not shipped
    keep["state_dict"] = {k: v for k, v in full_state_dict(ckpt).items() if k in own}
    if averaged_only:
        keep["state_dict"] = averaged_only_state_dict(keep["state_dict"])
        keep["averaged_only"] = True
    else:
        keep.pop("averaged_only", None)
    if "conditions" not in keep and "datamodule_hyper_parameters" in keep:
        keep["conditions"] = checkpoint_conditions(src, ckpt)
    created = [p for p in [dst.parent, *dst.parent.parents] if not p.exists()]
    made: list[str] = []
    try:
        try:
            dst.parent.mkdir(parents=True, exist_ok=True)
            for target in (dst, card):
                made.append(str(temporary_file(target)))
        except PermissionError as err:
            raise PermissionError(f"--to {dst}: folder {dst.parent} is not writable ({err.strerror})") from None
        tmp_w, tmp_c = made
        try:
            torch.save(keep, tmp_w)
        except RuntimeError as err:  # torch's zip writer reports a failed write as "unexpected pos"
            import shutil

            free = shutil.disk_usage(dst.parent).free
            why = (
                "no space left on device"
                if free < 64 * 1024**2
                else f"the write failed ({str(err).splitlines()[0][:120]})"
            )
            raise OSError(
                errno.ENOSPC if free < 64 * 1024**2 else errno.EIO, f"--to {dst}: {why}; nothing was replaced"
            ) from None
        module = load_module(tmp_w)  # proves the file to ship rebuilds its model
        data = Path(tmp_w).read_bytes()
        text = card_text(
            keep,
            sum(p.numel() for p in module.parameters()),
            dst.name,
            len(data),
            hashlib.sha256(data).hexdigest(),
            metrics_csv,
            wall_seconds,
            list(weaknesses),
        )
        Path(tmp_c).write_text(text)
        for tmp in made:
            os.chmod(tmp, user_mode())
        backup = None
        if dst.exists():
            backup = str(dst.with_name(f".{dst.name}.{os.getpid()}-previous"))
            os.link(dst, backup)
            made.append(backup)
        os.replace(tmp_w, dst)
        try:
            os.replace(tmp_c, card)
        except BaseException:
            if backup:
                os.replace(backup, dst)
            else:
                os.unlink(dst)
            raise
    except BaseException:
        for tmp in made:  # the temporaries first, so the folders this call made are empty again
            if os.path.exists(tmp):
                os.unlink(tmp)
        for d in created:  # innermost first: only folders this call made, and only if empty
            try:
                d.rmdir()
            except OSError:
                break
        raise
    finally:
        for tmp in made:
            if os.path.exists(tmp):
                os.unlink(tmp)
    for target in (dst, card):  # what a killed export (kill -9) left behind
        remove_stale(target)
    return dst, card


def main(argv=None) -> int:
    """``python -m surrogates.checkpoints export RUN_CKPT --to checkpoints/<model>/model.ckpt [--force]``."""
    import argparse

    from ..cli import run_cli

    ap = argparse.ArgumentParser(
        prog="python -m surrogates.checkpoints",
        description="Ship a training checkpoint: a weights-only copy plus its model card beside it.",
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="weights-only copy of a run's checkpoint with its model card (all or nothing)")
    ex.add_argument("ckpt", help="a checkpoint under outputs/train/<model>/<time>/checkpoints/")
    ex.add_argument("--to", required=True, help="destination file, e.g. checkpoints/patchgan/model.ckpt")
    ex.add_argument("--force", action="store_true", help="replace an existing destination and its card")
    ex.add_argument(
        "--metrics", default=None, help="the run's csv/version_0/metrics.csv (found beside the run when omitted)"
    )
    ex.add_argument("--wall-seconds", type=float, default=None)
    ex.add_argument("--weakness", action="append", default=[])
    ex.add_argument(
        "--averaged-only",
        action="store_true",
        help="store the averaged generator alone (the raw one is rebuilt from it on load)",
    )
    a = ap.parse_args(argv)

    def export() -> int:
        from .card import find_metrics

        src = Path(a.ckpt)
        metrics = Path(a.metrics) if a.metrics else (find_metrics(src) if src.is_file() else None)
        if a.metrics and not metrics.is_file():
            raise FileNotFoundError(f"--metrics {metrics}: file not found")
        if a.wall_seconds is not None and not a.wall_seconds > 0:
            raise ValueError(f"--wall-seconds: expected a positive number of seconds, got {a.wall_seconds}")
        weights, card = export_checkpoint(
            src, Path(a.to), metrics, a.wall_seconds, a.weakness, force=a.force, averaged_only=a.averaged_only
        )
        print(f"{weights}\n{card}")
        return 0

    return run_cli(export, "python -m surrogates.checkpoints export")
