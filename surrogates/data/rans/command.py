"""``python -m surrogates.data rans``: the options checked before anything runs, the conditions
solved (resumable, sharded), the dataset file and its data card written."""

from __future__ import annotations

import sys

import numpy as np

from ..build import summarise

SAMPLE_GRIDS = (8, 16, 32, 64, 128, 256)  # aligned with the 32^3 background cells (docs/rans.md)


def _parse_sample(text: str) -> list[int]:
    try:
        sample = sorted({int(v) for v in str(text).split(",") if v.strip()})
    except ValueError:
        raise ValueError(f"--sample: expected comma-separated whole numbers of voxels per axis, got {text!r}") from None
    bad = [r for r in sample if r not in SAMPLE_GRIDS]
    if not sample or bad:
        raise ValueError(
            f"--sample {text}: expected resolutions from {', '.join(map(str, SAMPLE_GRIDS))} "
            "(grids whose voxels align with the mesh's 4.84 m background cells)"
        )
    return sample


def _check_rans_options(a) -> list[int]:
    """Every option value refused before anything is solved; returns the sampled grids."""
    import math

    sample = _parse_sample(a.sample)
    if a.resolution not in sample:
        raise ValueError(f"--resolution {a.resolution}: expected one of --sample {a.sample}")
    if not (10 <= a.max_iterations <= 1_000_000):
        raise ValueError(f"--max-iterations: expected a whole number in 10..1000000, got {a.max_iterations}")
    if not (math.isfinite(a.timeout) and a.timeout >= 1):
        raise ValueError(f"--timeout: expected seconds >= 1 (finite), got {a.timeout:g}")
    if not (math.isfinite(a.residual) and 0 < a.residual < 1):
        raise ValueError(f"--residual: expected a target in (0, 1), got {a.residual:g}")
    if a.workers < 1:
        raise ValueError(f"--workers: expected a whole number >= 1, got {a.workers}")
    return sample


def _check_out_writable(out: str) -> None:
    """Before hours of solving: the folder of --out takes a file."""
    from pathlib import Path

    from ...atomic import temporary_file

    target = Path(out)
    try:
        temporary_file(target).unlink()
    except OSError as err:
        raise OSError(err.errno, f"--out {out}: cannot write a file there ({err.strerror or err})") from None


def run_rans(a) -> int:
    from pathlib import Path

    from .build import run_conditions
    from .card import write_card
    from .case import CaseSettings
    from .conditions import plan_conditions, solver_name
    from .dataset import write_rans_dataset
    from .processes import Stopped
    from .solver import require_openfoam

    if a.out is None and a.shard is None:
        raise ValueError("--out: expected a dataset file path (only --shard runs may leave it out)")
    sample = _check_rans_options(a)
    if Path(a.cases).exists() and not Path(a.cases).is_dir():
        raise ValueError(f"--cases {a.cases}: is a file; expected the folder of the case folders")
    from .propulsion import calibrated_propeller

    prop = None if a.propeller == "none" else calibrated_propeller(swirl=not a.no_swirl)
    settings = CaseSettings(
        mesh=a.mesh,
        residual=a.residual,
        max_iterations=a.max_iterations,
        procs=a.procs,
        propeller=prop,
        layers=not a.no_layers,
        turbulence=a.turbulence,
        bay_open=a.bay_open,
    )
    pairs = plan_conditions(a.speeds, a.angles, a.shard)
    if a.skip_done:
        from ..ranges import condition_key
        from .dataset import conditions_done

        done = conditions_done([p for p in a.skip_done.split(",") if p], settings)
        pairs = [(s, x) for s, x in pairs if condition_key(s, x) not in done]
        print(f"--skip-done: {len(done)} conditions already built; {len(pairs)} to go")
        if not pairs:
            print("nothing to build: every condition is in the --skip-done files (join them with merge)")
            return 0
    if a.out is not None:
        _check_out_writable(a.out)
    solver = None
    if a.collect:
        if a.out is None:
            raise ValueError("--collect: expected --out, the dataset file to write")
        if not (Path(a.cases) / settings.mesh).is_dir():
            raise FileNotFoundError(f"--cases {a.cases}: no {settings.mesh} case folders to collect")
    else:
        solver = solver_name(require_openfoam(), settings.turbulence)
        try:
            result = run_conditions(
                a.cases,
                pairs,
                settings,
                workers=a.workers,
                resolutions=sample,
                keep_fields=a.keep_fields,
                retry_failed=a.retry_failed,
                timeout=a.timeout,
            )
        except (KeyboardInterrupt, Stopped) as stop:
            code = stop.exit_code if isinstance(stop, Stopped) else 130
            name = stop.args[0] if isinstance(stop, Stopped) else "stopped by SIGINT"
            print(
                f"python -m surrogates.data rans: {name}: the workers and their solvers were ended; the conditions "
                "being solved were not recorded; run the same command again to resume",
                file=sys.stderr,
            )
            return code
        walls = [
            p["wall_s"] for p in result.records.values() if isinstance(p, dict) and p["converged"] and "wall_s" in p
        ]
        if walls:
            print(
                f"{len(walls)} converged, wall time per condition {np.median(walls):.0f} s median "
                f"({min(walls):.0f}-{max(walls):.0f} s)"
            )
    if a.shard is not None and not a.collect:
        everything = plan_conditions(a.speeds, a.angles)
        if a.out is None:
            return 0
        from .dataset import usable_conditions
        from .records import case_identity

        good, _, _ = usable_conditions(
            Path(a.cases) / settings.mesh, everything, lambda s: case_identity(settings, solver, speed=s), a.resolution
        )
        if len(good) < len(everything):
            print(
                f"--out {a.out} not written: {len(good)} of the {len(everything)} conditions of every shard are done; "
                "the shard that finishes last writes it (or use --collect for a partial file)"
            )
            return 0
        pairs = everything
    path, left_out = write_rans_dataset(
        a.out, a.cases, pairs, settings, a.resolution, dtype=a.dtype, vectors=not a.no_vectors, solver=solver
    )
    for line in left_out:
        print(f"left out: {line}")
    print(
        f"wrote {path}: {len(pairs) - len(left_out)} of {len(pairs)} conditions"
        + (f", {len(left_out)} left out" if left_out else "")
    )
    print(f"wrote {write_card(path, a.command_line)}")
    print(summarise(path).text())
    return 0
