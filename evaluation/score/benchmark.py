"""The planning benchmark per condition (docs/evaluation.md), cached per (condition, planner).
One concept over 300 lines: computing and caching the (condition, row) records.

For each condition: 36 seeded starts on the face x = R-1, the same for every row; rows from the
baseline sources (``current``, ``cfd``, the paper's A*) and the given surrogate sources
(``evaluation/score/sources.py``); every path scored on the ground truth and kept in the record. Each
(condition, planner) result is a small JSON file named by a key over everything it depends on
(dataset, condition, starts, source fingerprint, settings), written atomically, so an
interrupted run resumes where it stopped and gives identical tables.
"""

from __future__ import annotations

import logging
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence


from planning import (
    FieldThresholds,
    condition_starts,
    plan,
)

from evaluation.score.cache import cache_path, check_cfd_optimal, read_entry, write_entry
from evaluation.score.path_columns import score_paths, trajectory_columns
from evaluation.score.records import Record, encode_paths
from evaluation.score.workers import retain_freed_memory, start_worker
from evaluation.score.sources import FIELD, PAPER_ASTAR, TRAJECTORY, baseline_sources


@dataclass(frozen=True)
class BenchmarkSettings:
    dataset: str
    n_starts: int = 36
    seed: int = 0
    wake_radius_m: float = 10.0
    data_range: float = 1.0
    paper_heuristic: bool = False  # also run the paper's mean-drag A* on the cfd field
    fid_encoder: str | None = None
    lpips_net: str = "alex"
    torch_threads: int = 1
    tie_break_samples: int = 5  # random tie-breaks of `current`: the noise floor of every benefit
    device: str = "cpu"  # reconstruction scores (SSIM, Frechet features, LPIPS) run here; the search stays on the CPU


def all_rows(settings: BenchmarkSettings, sources: Sequence) -> list:
    """Every row source of a run: the baselines, then the given surrogate sources."""
    return baseline_sources(settings.paper_heuristic, settings.tie_break_samples) + list(sources)


def planner_keys(settings: BenchmarkSettings, sources: Sequence) -> list[tuple[str, str, bool]]:
    """(name, cache fingerprint, scored on reconstruction too) for every row of a run: only
    field surrogates have a predicted field to score."""
    return [(s.name, s.fingerprint, s.kind == FIELD) for s in all_rows(settings, sources)]


log = logging.getLogger(__name__)


# --- per-process state (workers load the dataset and models once) ------------------------------
_STATE: dict = {}


def _state(settings: BenchmarkSettings) -> dict:
    if _STATE.get("settings") != settings:
        from surrogates.data import load_dataset

        try:
            import torch

            torch.set_num_threads(settings.torch_threads)
        except ImportError:  # pragma: no cover
            pass
        _STATE.clear()
        _STATE["settings"] = settings
        _STATE["data"] = load_dataset(settings.dataset)
        _STATE["fid"] = None
        _STATE["lpips"] = None
        _STATE["lpips_reason"] = None
    return _STATE


def _fid_features(settings):
    st = _state(settings)
    if st["fid"] is None and settings.fid_encoder:
        from surrogates.checkpoints.loading import load_module
        from surrogates.models.fid_encoder import FIDFeatures

        st["fid"] = FIDFeatures(
            load_module(settings.fid_encoder, expect="FIDEncoderModule", role="fid_encoder").encoder.to(settings.device)
        )
    return st["fid"]


def _lpips(settings):
    st = _state(settings)
    if st["lpips"] is None and st["lpips_reason"] is None:
        from evaluation.score.reconstruction import load_lpips

        st["lpips"], st["lpips_reason"] = load_lpips(settings.lpips_net)
        if st["lpips"] is not None:
            st["lpips"] = st["lpips"].to(settings.device)
    return st["lpips"]


def run_condition(
    settings: BenchmarkSettings,
    sources: Sequence,
    cache_dir: str,
    index: int,
    reconstruction: bool,
    only: Sequence[str] | None = None,
) -> list[str]:
    """Compute every row of condition ``index`` (those named in ``only``, when given) missing
    from the cache; returns their names."""
    st = _state(settings)
    ds = st["data"]
    speed, angle = float(ds.speed[index]), float(ds.angle[index])
    cache_dir = Path(cache_dir)
    todo = []
    for src in all_rows(settings, sources):
        if only is not None and src.name not in only:
            continue
        rec = reconstruction and src.kind == FIELD
        path = cache_path(cache_dir, settings, index, speed, angle, src.name, src.fingerprint, rec)
        if path.exists():
            entry, why = read_entry(path, settings.n_starts)
            if entry is not None:
                continue
            log.warning("%s: cache entry of row '%s', condition %d %s: computing it again", path, src.name, index, why)
        todo.append((src, path, rec))
    if not todo:
        return []
    truth, starts, thresholds = _condition(st, settings, index, speed, angle)
    solid, goal, h = ds.solid, ds.goal_index, ds.voxel_m
    head = {"index": index, "speed": speed, "angle": angle, "starts": starts.tolist()}
    for src, path, rec in todo:
        if src.kind == TRAJECTORY:
            rec = Record.from_entry(
                {
                    "planner": src.name,
                    "kind": src.kind,
                    **head,
                    **trajectory_columns(src, ds, speed, angle, starts, truth, thresholds),
                },
                str(path),
            )
            write_entry(path, rec.to_entry())
            continue
        field, field_s = src.predict(speed, angle, ds.resolution, truth, solid)
        seeds = range(src.tie_break_samples)  # current's noise floor, from its own search
        res = plan(field, solid, goal, starts, h, method=src.method, heuristic=src.heuristic, tie_break_seeds=seeds)
        out = {
            "planner": src.name,
            "kind": src.kind,
            **head,
            "planned_cost_j": res.costs.tolist(),
            "search_seconds": res.search_seconds,
            "field_seconds": field_s,
            "queue": res.queue,
            **score_paths(res.paths, truth, solid, h, speed, thresholds),
            "paths": encode_paths(res.paths, solid.shape),
        }
        out.update(src.record_extras(res.paths, speed, angle, ds.resolution, h))
        if src.tie_break_samples > 0:
            sets = [score_paths(paths, truth, solid, h, speed, thresholds) for paths in res.tie_break_paths]
            out["energy_j_tie_breaks"] = [c["energy_j"] for c in sets]
            out["high_velocity_cells_tie_breaks"] = [c["high_velocity_cells"] for c in sets]
        if rec:
            out.update(
                _reconstruction(settings, field / speed, truth / speed, solid, angle, ds.resolution, ds.domain_m[0])
            )
        write_entry(path, Record.from_entry(out, str(path)).to_entry())
    return [src.name for src, _, _ in todo]


def _condition(st: dict, settings: BenchmarkSettings, index: int, speed: float, angle: float):
    """(truth (R, R, R) m/s, starts (K, 3), FieldThresholds) of condition ``index``, kept for the
    worker's last condition: a sweep's jobs come condition by condition (the baselines, then each
    checkpoint), so each after the first skips the HDF5 read and the truth's statistics."""
    hit = st.get("condition")
    if hit is None or hit[0] != index:
        ds = st["data"]
        truth = ds.velocity[index]
        truth.setflags(write=False)  # shared by the condition's jobs: none may alter it
        starts = condition_starts(ds.solid, speed, angle, settings.n_starts, settings.seed)
        hit = (index, truth, starts, FieldThresholds.of(truth, ds.solid, speed))
        st["condition"] = hit
    return hit[1:]


def _reconstruction(settings, pred, truth, solid, angle, R, domain_m) -> dict:
    from surrogates.data.regions import cached_wake_region_mask

    from evaluation.score.reconstruction import field_scores, fid_feature_vectors, lpips_values, masked_pair

    wake = cached_wake_region_mask(R, float(angle), float(settings.wake_radius_m), float(domain_m))
    scores = field_scores(pred, truth, solid, wake, settings.data_range, settings.device)
    out: dict = {"recon": asdict(scores)}
    pairs = masked_pair(pred, truth, solid, wake, settings.device)
    feats = _fid_features(settings)
    out["fid_features"] = fid_feature_vectors(feats, pairs) if feats is not None else None
    lp = _lpips(settings)
    out["lpips"] = lpips_values(lp, pairs) if lp is not None else None
    out["lpips_reason"] = _state(settings)["lpips_reason"]
    return out


def run_benchmark(
    settings: BenchmarkSettings,
    sources: Sequence,
    cache_dir: str | Path,
    indices: Sequence[int],
    reconstruction_indices: Sequence[int] = (),
    n_jobs: int = 1,
    progress: bool = True,
    comparison_indices: Sequence[int] = (),
) -> dict:
    """Fill the cache for ``indices``; returns counts and wall time.

    Work is split into jobs of one condition and one group of rows: the baselines (``current``,
    ``cfd``, the paper's A*, the trajectory rows) once per condition, shared by every checkpoint,
    and each field checkpoint apart, so a sweep of many checkpoints runs in parallel over
    (checkpoint, condition) pairs. Jobs whose results are all cached cost nothing.
    ``comparison_indices``: conditions scored only for the side-by-side headline; the rows it
    never reads there (:data:`COMPARISON_SKIPS`) are not computed for them.
    """
    t0 = time.perf_counter()
    recon = set(int(i) for i in reconstruction_indices)
    field_names = [s.name for s in sources if s.kind == FIELD]
    shared = [n for n, _, _ in planner_keys(settings, sources) if n not in field_names]
    # one job per field source; the rows of one ensemble share a job (members predicted once)
    by_group: dict[str, list[str]] = {}
    for s in sources:
        if s.kind == FIELD:
            by_group.setdefault(s.job_group, []).append(s.name)
    groups = [shared] + list(by_group.values())
    comparison = set(int(i) for i in comparison_indices)
    jobs = [(int(i), int(i) in recon, _needed(g, int(i) in comparison)) for i in indices for g in groups]
    computed = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="(condition, rows) jobs", unit="job")
    if n_jobs <= 1:
        retain_freed_memory()  # process-wide, as in the workers: the caller's process keeps its peak memory
        for i, r, g in jobs:
            computed += len(run_condition(settings, sources, str(cache_dir), i, r, g))
            if bar:
                bar.update()
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(
            max_workers=n_jobs, mp_context=mp.get_context("spawn"), initializer=start_worker, initargs=(os.getpid(),)
        ) as ex:
            futs = [ex.submit(run_condition, settings, list(sources), str(cache_dir), i, r, g) for i, r, g in jobs]
            for f in futs:
                computed += len(f.result())
                if bar:
                    bar.update()
    if bar:
        bar.close()
    return {"conditions": len(indices), "jobs": len(jobs), "computed": computed, "seconds": time.perf_counter() - t0}


# Rows a comparison condition (side-by-side headline only) never reads: the paper's A* feeds the
# optimality-gap table, which is on the held-out conditions alone (0.1 s per condition at 128^3).
COMPARISON_SKIPS = frozenset({PAPER_ASTAR})


def _needed(group: list[str], comparison: bool) -> list[str]:
    return [n for n in group if n not in COMPARISON_SKIPS] if comparison else group


def load_records(
    settings: BenchmarkSettings,
    sources: Sequence,
    cache_dir: str | Path,
    indices: Sequence[int],
    reconstruction_indices: Sequence[int] = (),
    comparison_indices: Sequence[int] = (),
) -> list[Record]:
    """Every cached record for ``indices`` (without :data:`COMPARISON_SKIPS` on
    ``comparison_indices``); raises if one is missing (run the benchmark first)."""
    from surrogates.data import load_dataset

    ds = load_dataset(settings.dataset)
    recon = set(int(i) for i in reconstruction_indices)
    comparison = set(int(i) for i in comparison_indices)
    out = []
    for i in indices:
        i = int(i)
        for name, fp, field_source in planner_keys(settings, sources):
            if i in comparison and name in COMPARISON_SKIPS:
                continue
            rec = i in recon and field_source
            p = cache_path(Path(cache_dir), settings, i, float(ds.speed[i]), float(ds.angle[i]), name, fp, rec)
            if not p.exists():
                raise FileNotFoundError(
                    f"{p}: result of planner '{name}' for condition {i} missing; run the benchmark for it"
                )
            entry, why = read_entry(p, settings.n_starts)
            if entry is None:
                raise ValueError(
                    f"{p}: cache entry of row '{name}', condition {i}: {why}; run the evaluation again to recompute it"
                )
            out.append(Record.from_entry(entry, str(p)))
    ds.close()
    check_cfd_optimal(out)
    return out
