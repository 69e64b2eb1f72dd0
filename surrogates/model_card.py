"""Ship a trained checkpoint: weights-only export plus a model card.

    python -m surrogates.model_card RUN_CKPT --out checkpoints/patchgan [--metrics metrics.csv]
        [--wall-seconds 540] [--weakness "..."]

Writes ``model.ckpt`` (module class, hyperparameters, state_dict and step counters; no optimiser
or loop state; loads through the same weights_only path as any checkpoint) and ``MODEL_CARD.md``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from .checkpoints import export_weights, load_module, read_checkpoint


def last_metrics(metrics_csv: Path) -> tuple[dict[str, float], list[dict[str, str]]]:
    """Last logged value of every column, and the validation rows (one per epoch)."""
    last: dict[str, float] = {}
    val_rows = []
    with open(metrics_csv) as fh:
        for row in csv.DictReader(fh):
            for k, v in row.items():
                if v not in ("", None):
                    last[k] = float(v)
            if any(k.startswith("val/") and v for k, v in row.items()):
                val_rows.append(row)
    return last, val_rows


def _source_of(path) -> str:
    """The dataset's ``source`` attr, read when the card is written (the data sit beside the run)."""
    try:
        from .data import load_dataset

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


def write_card(src: Path, out_dir: Path, metrics_csv: Path | None, wall_seconds: float | None, weaknesses: list[str], filename: str = "model.ckpt") -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    dst = export_weights(src, out_dir / filename)
    ck = read_checkpoint(dst)
    module = load_module(dst)  # proves the shipped file rebuilds its model
    hp = ck["hyper_parameters"]
    n_params = sum(p.numel() for p in module.parameters())
    lines = [f"# Model card: {hp.get('name', ck['module_class'])}", ""]
    lines += [f"* Module: `{ck['module_class']}`, {n_params / 1e6:.2f} M parameters, file `model.ckpt` ({dst.stat().st_size / 1e6:.1f} MB, weights only)."]
    lines += [f"* Training: {ck.get('epoch', 0) + 1} epochs, {ck.get('global_step', 0)} optimiser steps" + (f" ({ck['batches_seen']} batches)" if "batches_seen" in ck else "") + (f", {wall_seconds / 60:.1f} min wall time on a 2-core CPU (no GPU)" if wall_seconds else "") + "."]
    data = ck.get("datamodule_hyper_parameters") or read_checkpoint(src).get("datamodule_hyper_parameters", {})
    if data:
        lines += [f"* Data: `{data.get('path')}` ({_source_of(data.get('path'))}, {data.get('resolution')}^3), condition split fractions {data.get('fractions')}, seed {data.get('seed')}" + (f", planner `{data.get('planner')}`, {data.get('extra_starts')} extra starts per condition" if "planner" in data else "") + "."]
    cond = ck.get("conditions")
    if cond:
        lines += [f"* Conditions (source `{cond['source']}`): {len(cond['train'])} trained on, {len(cond['val'])} validated on, {len(cond.get('test', []))} held out as test (recorded in the checkpoint; `evaluate.py` plans on held-out conditions by default)."]
    if "perceptual_active" in ck:
        lines += [f"* Perceptual (VGG-19) loss active: {ck['perceptual_active']} (no local VGG-19 weights on the training machine)." if not ck["perceptual_active"] else "* Perceptual (VGG-19) loss active: True."]
    if metrics_csv and metrics_csv.exists():
        last, val_rows = last_metrics(metrics_csv)
        vals = {k: v for k, v in last.items() if k.startswith("val/")}
        # a checkpoint picked from the middle of a run is described by its own epoch's row
        mine = [r for r in val_rows if r.get("epoch") not in ("", None) and int(float(r["epoch"])) == int(ck.get("epoch", -1))]
        if mine:
            vals = {k: float(v) for k, v in mine[-1].items() if k.startswith("val/") and v not in ("", None)}
        title = f"## Validation at epoch {ck.get('epoch')} (validation conditions, never trained on; v / U)" if mine else "## Validation (last logged; validation conditions, never trained on; v / U)"
        lines += ["", title, ""]
        lines += ["| " + " | ".join(vals) + " |", "|" + "---|" * len(vals), "| " + " | ".join(f"{v:.4g}" for v in vals.values()) + " |"]
        if val_rows:
            keys = [k for k in val_rows[0] if k.startswith("val/")]
            lines += ["", "Curve (per validation epoch):", "", "| epoch | logged step (batches) | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]
            for r in val_rows:
                shipped = " (this checkpoint)" if mine and r is mine[-1] else ""
                lines.append(f"| {r['epoch']}{shipped} | {r['step']} | " + " | ".join(f"{float(r[k]):.4g}" if r.get(k) else "" for k in keys) + " |")
    lines += ["", "## Configuration", "", "```json", json.dumps(hp, indent=1, default=str), "```", ""]
    if weaknesses:
        lines += ["## Known weaknesses", ""] + [f"* {w}" for w in weaknesses] + [""]
    card = out_dir / "MODEL_CARD.md"
    card.write_text("\n".join(lines))
    return card


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m surrogates.model_card", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ckpt")
    ap.add_argument("--out", required=True)
    ap.add_argument("--metrics", default=None)
    ap.add_argument("--wall-seconds", type=float, default=None)
    ap.add_argument("--weakness", action="append", default=[])
    a = ap.parse_args(argv)
    print(write_card(Path(a.ckpt), Path(a.out), Path(a.metrics) if a.metrics else None, a.wall_seconds, a.weakness))
    return 0


if __name__ == "__main__":
    sys.exit(main())
