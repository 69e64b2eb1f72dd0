"""Calibrate the synthetic wakes against the paper's CFD-vs-current planning benefit.

    python -m studies.calibrate --resolution 64 [--speeds 0.1:5.0:0.1] [--angles 0:50:5]
        [--param wake_width_m=6 --param crossflow_deficit=0.8 ...] [--n-jobs 2]

Builds a synthetic dataset with the given generator parameters (in a temporary folder unless
--dataset names one), runs the ``cfd`` against ``current`` benchmark (36 seeded starts per
condition, the paper's 20 bins) and prints, for the paper's eight representative bins (its table
of the benefit of CFD knowledge), the paper's value beside ours and their ratio, then our 20-bin
table and the pass/fail of the calibration criteria.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from surrogates.cli import run_cli

from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.report.bins import Bins
from evaluation.report.aggregate import Aggregate
from evaluation.report.benefit import cfd_change

from evaluation.report.paper import COLUMNS, PAPER, PAPER_ANGLE_BIN, PAPER_SPEED_GROUPS


def required_within(available: int) -> int:
    """Representative bins that must fall within +-30 %: 6 of the paper's 8, and the same
    share (rounded up) of those a subset of speeds fills (3 of 4 for two speeds)."""
    return int(np.ceil(0.75 * available - 1e-9))


def bin_changes(agg: Aggregate, si: int, ai: int) -> tuple[float, float, float, float] | None:
    """Our four columns for one bin, signed like the paper's table (positive = paper's sense)."""
    m = agg.bin_mask(si, ai)
    if not m.any():
        return None
    return (
        -cfd_change(agg, "energy_j", m),
        cfd_change(agg, "length_m", m),
        -cfd_change(agg, "high_velocity_cells", m),
        cfd_change(agg, "turbulent_cells", m),
    )


def representative(agg: Aggregate) -> dict:
    out = {}
    for (sg, ag), _ in PAPER.items():
        vals = [bin_changes(agg, si, PAPER_ANGLE_BIN[ag]) for si in PAPER_SPEED_GROUPS[sg]]
        vals = [v for v in vals if v is not None]
        out[(sg, ag)] = tuple(float(np.mean([v[k] for v in vals])) for k in range(4)) if vals else None
    return out


def report(agg: Aggregate) -> tuple[str, dict]:
    lines = []
    rep = representative(agg)
    lines.append("Representative bins: paper | ours | ratio ours/paper")
    lines.append(f"{'speed':>8} {'angle':>6} | " + " | ".join(f"{c:>28}" for c in COLUMNS))
    energy_ok = 0
    available = 0
    for key, paper in PAPER.items():
        ours = rep[key]
        if ours is None:
            lines.append(f"{key[0]:>8} {key[1]:>6} | (no conditions)")
            continue
        available += 1
        cells = []
        for p, o in zip(paper, ours):
            cells.append(f"{p:6.1f} | {o:6.1f} | {o / p:5.2f}".rjust(28))
        within = abs(ours[0] / paper[0] - 1) <= 0.30
        energy_ok += within
        lines.append(
            f"{key[0]:>8} {key[1]:>6} | " + " | ".join(cells) + ("" if within else "   <- energy outside +-30 %")
        )
    lines.append("")
    lines.append("All bins (ours): energy saving %, length increase %, high-velocity saved %, turbulent increase %")
    signs_ok = True
    rises = []
    S, A = agg.bins.shape
    for si in range(S):
        row = []
        for ai in range(A):
            v = bin_changes(agg, si, ai)
            if v is None:
                row.append("      (none)      ")
                continue
            ok = v[0] > 0 and v[1] > 0 and v[2] > 0 and v[3] > 0
            signs_ok &= ok
            row.append(f"{v[0]:5.1f} {v[1]:5.1f} {v[2]:5.1f} {v[3]:6.1f}{'' if ok else '!'}")
        lo, hi = bin_changes(agg, si, 0), bin_changes(agg, si, A - 1)
        if lo is not None and hi is not None:
            rises.append(hi[0] > lo[0])
        lines.append(f"{agg.bins.speed_label(si):>12}: " + " | ".join(row))
    lines.append(
        "  (columns: " + ", ".join(agg.bins.angle_label(a) for a in range(A)) + "; '!' = a sign differs from the paper)"
    )
    need = required_within(available)
    verdict = {
        "signs_match_everywhere": bool(signs_ok),
        "energy_within_30pct_bins": int(energy_ok),
        "representative_bins_with_data": int(available),
        "energy_within_30pct_ok": available > 0 and energy_ok >= need,
        "energy_rises_with_angle_every_speed": bool(rises) and all(rises),
    }
    lines.append("")
    lines.append(
        f"criteria: signs match in all bins: {verdict['signs_match_everywhere']}; energy within +-30 % in "
        f"{energy_ok}/{available} representative bins with data (need {need}): {verdict['energy_within_30pct_ok']}; "
        f"energy saving rises from 0-15 to 45-50 deg at every speed: {verdict['energy_rises_with_angle_every_speed']}"
    )
    return "\n".join(lines), verdict


def calibrate(
    resolution: int,
    speeds: str,
    angles: str,
    params: dict,
    dataset: str | None = None,
    n_jobs: int = 2,
    run_dir: str | None = None,
) -> tuple[str, dict, float]:
    from surrogates.data.build import build_synthetic
    from surrogates.data.synthetic import WakeParameters

    t0 = time.perf_counter()
    wp = dataclasses.replace(WakeParameters(), **params)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(dataset) if dataset else Path(tmp) / f"calib_{resolution}.h5"
        if not path.exists():
            build_synthetic(path, resolution, speeds, angles, params=wp)
        elif params:
            raise ValueError(
                f"--param: has no effect on the existing --dataset {path} (its fields are already "
                "drawn); leave out --dataset to build one"
            )
        settings = BenchmarkSettings(dataset=str(path), tie_break_samples=0)
        from surrogates.data import load_dataset

        from evaluation.score.selection import select_conditions

        ds = load_dataset(path)
        if ds.resolution != int(resolution):
            raise ValueError(f"--dataset {path}: a {ds.resolution}^3 file, but --resolution {resolution}")
        idx = [int(i) for i in select_conditions(ds.speed, ds.angle, speeds, angles)]  # the asked subset, as labelled
        ds.close()
        cache = Path(run_dir) if run_dir else Path(tmp) / "cache"
        run_benchmark(settings, [], cache, idx, n_jobs=n_jobs, progress=False)
        agg = Aggregate(load_records(settings, [], cache, idx), Bins())
        text, verdict = report(agg)
    return text, verdict, time.perf_counter() - t0


def _parse_params(items: list[str]) -> dict:
    from surrogates.data.synthetic import WakeParameters

    fields = {f.name: f.type for f in dataclasses.fields(WakeParameters)}
    out = {}
    for it in items:
        k, _, v = it.partition("=")
        if k not in fields:
            raise ValueError(f"--param {it!r}: unknown parameter; expected one of {sorted(fields)}")
        try:
            out[k] = float(v)
        except ValueError:
            raise ValueError(f"--param {it!r}: expected name=number") from None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m studies.calibrate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--resolution", type=int, default=64)
    ap.add_argument("--speeds", default="0.1:5.0:0.1", help="LO:HI:STEP or a comma list (m/s)")
    ap.add_argument("--angles", default="0:50:5", help="LO:HI:STEP or a comma list (deg)")
    ap.add_argument("--param", action="append", default=[], help="WakeParameters override, name=value")
    ap.add_argument("--dataset", default=None, help="use (or build) this file instead of a temporary one")
    ap.add_argument("--n-jobs", type=int, default=2)
    a = ap.parse_args(argv)
    return run_cli(lambda: _run(a), "python -m studies.calibrate")


def _run(a) -> int:
    params = _parse_params(a.param)
    if a.dataset and Path(a.dataset).exists() and params:
        raise ValueError(
            f"--dataset {a.dataset} exists, so --param would not change it; name a new file or drop --param"
        )
    text, verdict, secs = calibrate(a.resolution, a.speeds, a.angles, params, a.dataset, a.n_jobs)
    print(text)
    print(f"wall time {secs:.1f} s ({a.resolution}^3, speeds {a.speeds}, angles {a.angles})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
