"""How much a training run's score depends on the epoch it stopped at.

``python -m studies.epoch_stability REPORT_CSV [--from-epoch 3] [--column "energy benefit %"]``
reads a report's ``table_reconstruction_vs_utility.csv`` (one row per checkpoint, named
``<run>_epochNNNN-stepNNNNNN`` when every epoch of a run was evaluated; an ensemble given per
epoch as ``+ensemble.<name>_epochNNNN.ckpt=[...]`` gives rows ``<name>_epochNNNN.<combine>``, one
run per combine rule) and prints, per run, the
score at every epoch and its mean, sample standard deviation, worst epoch and largest drop from
one epoch to the next over the epochs from ``--from-epoch`` on. With two or more runs it also
prints the largest difference between the runs' means (the seed-to-seed difference when the runs
differ only in ``seed``).

The statistics treat epochs as the samples they are (correlated, from one run): they describe
this run's curve, not an interval for the recipe.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surrogates.cli import run_cli

from evaluation.score.ensembles import COMBINES

# an ensemble row is named <name>.<combine> (evaluation.score.ensembles)
EPOCH_NAME = re.compile(rf"^(?P<run>.+?)_epoch(?P<epoch>\d+)(?:-step\d+)?(?P<combine>\.(?:{'|'.join(COMBINES)}))?$")


@dataclass(frozen=True)
class EpochStability:
    """One run's score over its epochs (units of the scored column, e.g. % of the cfd benefit)."""

    run: str
    epochs: tuple[int, ...]  # every epoch scored, ascending
    values: tuple[float, ...]  # the score at each of them
    from_epoch: int
    mean: float  # over epochs >= from_epoch
    sd: float  # sample standard deviation (ddof=1) over the same epochs; nan with one epoch
    worst: float
    worst_epoch: int
    largest_drop: float  # most negative change from one scored epoch to the next (<= 0), same epochs


def split_run_epoch(name: str) -> tuple[str, int] | None:
    """``'patchgan_..._epoch0003-step000880'`` -> ``('patchgan_...', 3)``; an ensemble row named
    per epoch, ``'seeds01_epoch0003.risk_q90'`` -> ``('seeds01.risk_q90', 3)``; None for a name
    without an epoch (a shipped checkpoint, a baseline row)."""
    m = EPOCH_NAME.match(name)
    return (m["run"] + (m["combine"] or ""), int(m["epoch"])) if m else None


def epoch_stability(scores: dict[str, dict[int, float]], from_epoch: int = 3) -> list[EpochStability]:
    """Per run (``{run: {epoch: score}}``), the statistics over epochs ``>= from_epoch``. Runs
    with no scored epoch there are left out; NaN scores (an undefined benefit) are refused."""
    out = []
    for run, by_epoch in scores.items():
        epochs = sorted(by_epoch)
        values = [float(by_epoch[e]) for e in epochs]
        bad = [e for e, v in zip(epochs, values) if not math.isfinite(v)]
        if bad:
            raise ValueError(f"run {run!r}: no finite score at epoch(s) {bad}")
        tail = [(e, v) for e, v in zip(epochs, values) if e >= from_epoch]
        if not tail:
            continue
        t = np.array([v for _, v in tail])
        i = int(np.argmin(t))
        drops = np.diff(t)
        out.append(
            EpochStability(
                run=run,
                epochs=tuple(epochs),
                values=tuple(values),
                from_epoch=from_epoch,
                mean=float(t.mean()),
                sd=float(t.std(ddof=1)) if len(t) > 1 else math.nan,
                worst=float(t[i]),
                worst_epoch=tail[i][0],
                largest_drop=float(min(0.0, drops.min())) if len(drops) else 0.0,
            )
        )
    return out


def read_scores(path: Path, column: str) -> dict[str, dict[int, float]]:
    """``{run: {epoch: score}}`` from a report CSV's ``checkpoint`` and ``column`` fields; rows
    whose name carries no epoch are skipped."""
    try:
        return _read_scores(path, column)
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text; expected a report's table_reconstruction_vs_utility.csv") from None
    except csv.Error as err:
        raise ValueError(
            f"{path}: not a readable CSV ({err}); expected a report's table_reconstruction_vs_utility.csv"
        ) from None


def _read_scores(path: Path, column: str) -> dict[str, dict[int, float]]:
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        fields = reader.fieldnames or []
        for need in ("checkpoint", column):
            if need not in fields:
                raise ValueError(f"{path}: no field {need!r}; the fields are {fields}")
        scores: dict[str, dict[int, float]] = {}
        for n, row in enumerate(reader, start=2):
            if None in row or any(v is None for v in row.values()):
                got = sum(v is not None for k, v in row.items() if k is not None) + len(row.get(None) or [])
                raise ValueError(f"{path}: line {n} has {got} fields where the header has {len(fields)}")
            hit = split_run_epoch(row["checkpoint"])
            if hit is None:
                continue
            run, epoch = hit
            raw = row[column]
            try:
                value = float(raw)
            except ValueError:
                raise ValueError(
                    f"{path}: field {column!r} of row {row['checkpoint']!r} is {raw!r}; expected a number"
                ) from None
            if epoch in scores.setdefault(run, {}):
                raise ValueError(f"{path}: run {run!r} has epoch {epoch} twice")
            scores[run][epoch] = value
    if not scores:
        raise ValueError(
            f"{path}: no row named <run>_epochNNNN[-stepNNNNNN]; evaluate every epoch's "
            "checkpoint of a run (experiment=sweep_study keeps them)"
        )
    return scores


def render(stats: list[EpochStability], column: str) -> str:
    """Markdown: the per-epoch table (a column per run), then the statistics table."""
    if not stats:
        return "no run has a scored epoch at or after --from-epoch\n"
    k = stats[0].from_epoch
    epochs = sorted({e for s in stats for e in s.epochs})
    lines = [
        f"{column}, per epoch",
        "",
        "| epoch | " + " | ".join(s.run for s in stats) + " |",
        "|---|" + "---|" * len(stats),
    ]
    for e in epochs:
        cells = [f"{dict(zip(s.epochs, s.values))[e]:.1f}" if e in s.epochs else "" for s in stats]
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"| run | mean, epochs {k}+ | sd, epochs {k}+ | worst, epochs {k}+ (epoch) | "
        f"largest drop between epochs ({k}+) |",
        "|---|---|---|---|---|",
    ]
    for s in stats:
        lines.append(
            f"| {s.run} | {s.mean:.1f} | {s.sd:.1f} | {s.worst:.1f} ({s.worst_epoch}) | {s.largest_drop:.1f} |"
        )
    if len(stats) > 1:
        means = [s.mean for s in stats]
        lines += ["", f"largest difference between the runs' means over epochs {k}+: {max(means) - min(means):.1f}"]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m studies.epoch_stability",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("report_csv", type=Path, help="a report's tables/table_reconstruction_vs_utility.csv")
    ap.add_argument("--from-epoch", type=int, default=3, help="first epoch of the statistics (default 3)")
    ap.add_argument("--column", default="energy benefit %", help='the scored field (default "energy benefit %%")')
    a = ap.parse_args(argv)

    def run() -> int:
        print(render(epoch_stability(read_scores(a.report_csv, a.column), a.from_epoch), a.column), end="")
        return 0

    return run_cli(run, "python -m studies.epoch_stability")


if __name__ == "__main__":
    raise SystemExit(main())
