"""Load checkpoints without unpickling arbitrary objects.

``torch.load(weights_only=True)`` admits only tensors and plain containers; the module class is
chosen from a fixed table by name, and its networks are rebuilt from the checkpoint's own
hyperparameters through :func:`surrogates.config.instantiate_safe` (our classes only).
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import torch


from .registry import KIND_LABELS, module_classes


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
    from .config import UnsafeConfigError, check_tree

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

    from .atomic import remove_stale, temporary_file, user_mode
    from .model_card import card_name, card_text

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
    from .data import load_dataset
    from .data.datamodule import conditions_record, datamodule_split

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


def main(argv=None) -> int:
    """``python -m surrogates.checkpoints export RUN_CKPT --to checkpoints/<model>/model.ckpt [--force]``."""
    import argparse

    from .cli import run_cli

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
        from .model_card import find_metrics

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


if __name__ == "__main__":
    import sys

    sys.exit(main())
