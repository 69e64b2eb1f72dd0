"""The text of a model card: what a shipped checkpoint is, how it was trained, its validation curve.

Pure rendering from the exported checkpoint dict, the rebuilt module and the run's CSV log; the
export command (``python -m surrogates.checkpoints export``) writes weights and card together.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path


def last_metrics(metrics_csv: Path) -> tuple[dict[str, float], list[dict[str, str]]]:
    """Last logged value of every column, and the validation rows (one per epoch)."""
    last: dict[str, float] = {}
    val_rows = []
    try:
        with open(metrics_csv, encoding="utf-8") as fh:
            for n, row in enumerate(csv.DictReader(fh), start=2):
                for k, v in row.items():
                    if v not in ("", None):
                        try:
                            last[k] = float(v)
                        except (TypeError, ValueError):
                            raise ValueError(
                                f"--metrics {metrics_csv}: line {n}, column {k!r}: expected a number, got "
                                f"{str(v)[:40]!r}"
                            ) from None
                if any(k.startswith("val/") and v for k, v in row.items()):
                    val_rows.append(row)
    except (UnicodeDecodeError, csv.Error) as err:
        raise ValueError(
            f"--metrics {metrics_csv}: not a Lightning metrics.csv ({type(err).__name__}: {str(err)[:80]})"
        ) from None
    return last, val_rows


def _source_of(path) -> str:
    """The dataset's ``source`` attr, read when the card is written (the data sit beside the run)."""
    try:
        from ..data import load_dataset

        ds = load_dataset(path)
        try:
            return ds.source
        finally:
            ds.close()
    except Exception as err:  # the card still gets written; it says why the source is missing
        return f"source not read: {type(err).__name__}"


def find_metrics(ckpt: Path) -> Path | None:
    """The CSV log of the run a checkpoint belongs to (``<run>/checkpoints/x.ckpt`` ->
    ``<run>/csv/version_*/metrics.csv``, newest), or None."""
    hits = sorted(ckpt.resolve().parent.parent.glob("csv/version_*/metrics.csv"), key=lambda p: p.stat().st_mtime)
    return hits[-1] if hits else None


def card_name(weights: str | Path) -> str:
    """The card file beside ``weights``: ``MODEL_CARD.md`` for ``model.ckpt``, else ``<stem>.MODEL_CARD.md``."""
    stem = Path(weights).stem
    return "MODEL_CARD.md" if stem == "model" else f"{stem}.MODEL_CARD.md"


def perceptual_line(ck: dict) -> str:
    """Which perceptual backbone trained the model, if any, and whether it was on."""
    rec = ck.get("perceptual") or {}
    weight = ((ck.get("hyper_parameters") or {}).get("loss") or {}).get("perceptual", 0.0)
    if rec.get("backbone") == "flow_encoder":
        state = f"on (weight {weight:g})" if rec.get("active") else "requested but not loaded"
        return (
            f"* Perceptual loss: {state}, flow encoder `{rec.get('file')}` (sha256 "
            f"{str(rec.get('sha256'))[:16]}), trained by this project."
        )
    if rec.get("backbone") == "vgg19" or ck.get("perceptual_active"):
        on = bool(rec.get("active", ck.get("perceptual_active")))
        return (
            "* Perceptual loss: VGG-19 slices, "
            f"{'on' if on else 'off (no local VGG-19 weights on the training machine)'}."
        )
    return "* Perceptual loss: off (model.loss.perceptual = 0)."


def card_text(
    ck: dict,
    n_params: int,
    weights_name: str,
    size_bytes: int,
    sha256: str,
    metrics_csv: Path | None,
    wall_seconds: float | None,
    weaknesses: list[str],
    hardware: str | None = None,
) -> str:
    """Markdown card for an exported checkpoint ``ck`` (the dict written as ``weights_name``)."""
    hp = ck["hyper_parameters"]
    hardware = hardware or ck.get("hardware")
    lines = [f"# Model card: {hp.get('name', ck['module_class'])}", ""]
    lines += [
        f"* Module: `{ck['module_class']}`, {n_params / 1e6:.2f} M parameters, file "
        f"`{weights_name}` ({size_bytes / 1e6:.1f} MB, weights only, sha256 "
        f"`{sha256[:16]}`)."
    ]
    if hp.get("ema_decay"):
        lines += [
            f"* Generator weight average: on (decay {hp['ema_decay']}, rampup "
            f"{hp.get('ema_rampup')}{', from the end of the adversarial hold' if hp.get('ema_after_hold') else ''}); "
            "evaluation and export use the averaged generator (`ema.module`)"
            + ("; this file stores it alone (`--averaged-only`)" if ck.get("averaged_only") else "")
            + "."
        ]
    hold, ramp = ((hp.get("loss") or {}).get(k, 0) for k in ("adversarial_hold", "adversarial_ramp"))
    if hold or ramp:
        lines += [
            f"* Adversarial warm-up: the content losses alone for {hold} batches, then the "
            f"adversarial weight rising linearly over {ramp}."
        ]
    train_line = f"* Training: {ck.get('epoch', 0) + 1} epochs, {ck.get('global_step', 0)} optimiser steps" + (
        f" ({ck['batches_seen']} batches)" if "batches_seen" in ck else ""
    )
    if wall_seconds:
        train_line += f", {wall_seconds / 60:.1f} min wall time" + (f" on {hardware}" if hardware else "")
    elif hardware:
        train_line += f", trained on {hardware}"
    lines += [train_line + "."]
    if ck.get("warm_start"):
        lines += [f"* Warm start: {ck['warm_start']}."]
    run = ck.get("run_config") or {}
    if isinstance(run.get("trainer"), dict) and run["trainer"].get("precision"):
        lines += [f"* Precision: `{run['trainer']['precision']}`."]
    data = ck.get("datamodule_hyper_parameters") or {}
    if data:
        lines += [
            f"* Data: `{data.get('path')}` ({_source_of(data.get('path'))}, {data.get('resolution')}^3), "
            + (
                f"condition split from `{data.get('split_file')}`"
                if data.get("split_file")
                else f"condition split fractions {data.get('fractions')}, seed {data.get('seed')}"
            )
            + (
                f", planner `{data.get('planner')}`, {data.get('extra_starts')} extra starts per condition"
                if "planner" in data
                else ""
            )
            + (
                f"; bagging: trained on the bootstrap resample {data.get('bootstrap')} of the training conditions"
                if data.get("bootstrap") is not None
                else ""
            )
            + "."
        ]
    cond = ck.get("conditions")
    if cond:
        lines += [
            f"* Conditions (source `{cond['source']}`): {len(cond['train'])} trained on, "
            f"{len(cond['val'])} validated on, {len(cond.get('test', []))} held out as test "
            "(recorded in the checkpoint; `evaluate.py` plans on held-out conditions by "
            "default)."
        ]
    lines += [perceptual_line(ck)] if "perceptual_active" in ck or "perceptual" in ck else []
    if metrics_csv and metrics_csv.exists():
        last, val_rows = last_metrics(metrics_csv)
        vals = {k: v for k, v in last.items() if k.startswith("val/")}
        # a checkpoint picked from the middle of a run is described by its own epoch's row
        same_epoch = [
            r
            for r in val_rows
            if r.get("epoch") not in ("", None) and int(float(r["epoch"])) == int(ck.get("epoch", -1))
        ]
        # a checkpoint saved mid-epoch (every_n_train_steps) precedes its epoch's validation:
        # that row describes later weights (logged steps count batches from 0)
        seen = ck.get("batches_seen")
        mine = [
            r for r in same_epoch if seen is None or r.get("step") in ("", None) or int(float(r["step"])) < int(seen)
        ]
        if mine:
            vals = {k: float(v) for k, v in mine[-1].items() if k.startswith("val/") and v not in ("", None)}
        if same_epoch and not mine:
            lines += [
                "",
                "## Validation: none ran at this checkpoint",
                "",
                f"It was saved after {seen} batches, inside epoch {ck.get('epoch')} and before "
                "that epoch's validation; the curve below describes the run's other weights.",
            ]
        else:
            title = (
                f"## Validation at epoch {ck.get('epoch')} (validation conditions, never trained on; v / U)"
                if mine
                else "## Validation (last logged; validation conditions, never trained on; v / U)"
            )
            lines += ["", title, ""]
            lines += [
                "| " + " | ".join(vals) + " |",
                "|" + "---|" * len(vals),
                "| " + " | ".join(f"{v:.4g}" for v in vals.values()) + " |",
            ]
        if val_rows:
            keys = [k for k in val_rows[0] if k.startswith("val/")]
            lines += [
                "",
                "Curve (per validation epoch):",
                "",
                "| epoch | logged step (batches) | " + " | ".join(keys) + " |",
                "|---|---|" + "---|" * len(keys),
            ]
            for r in val_rows:
                shipped = " (this checkpoint)" if mine and r is mine[-1] else ""
                lines.append(
                    f"| {r['epoch']}{shipped} | {r['step']} | "
                    + " | ".join(f"{float(r[k]):.4g}" if r.get(k) else "" for k in keys)
                    + " |"
                )
    lines += ["", "## Configuration", "", "```json", json.dumps(hp, indent=1, default=str), "```", ""]
    if weaknesses:
        lines += ["## Known weaknesses", ""] + [f"* {w}" for w in weaknesses] + [""]
    return "\n".join(lines)
