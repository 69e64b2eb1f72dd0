"""``evaluate(cfg)``: the plain function behind ``evaluate.py``, one straight line.

select the rows and conditions (``selection``) -> plan and score every (condition, row) into
the cache (``benchmark``; records keep the paths) -> load the records -> aggregate, render and
write the report (``report``) into a staged folder that replaces the old report whole.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from omegaconf import DictConfig

from surrogates.atomic import staged_folder
from surrogates.checkpoints.loading import load_module
from surrogates.data import load_dataset
from surrogates.data.build import ensure_synthetic
from surrogates.hardware import hardware_name
from surrogates.names import check_name, check_unique
from surrogates.symmetry import applies, check_symmetry

from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.report.summary import ReportContext, write_report
from evaluation.score.options import EvalOptions
from evaluation.score.conditions import describe
from evaluation.score.ensembles import ensemble_sources
from evaluation.score.plan import ConditionPlan, plan_conditions
from evaluation.score.selection import checkpoint_sources, provenances
from evaluation.score.sources import PathNNSource, file_fingerprint

log = logging.getLogger(__name__)


def row_provenance(src) -> dict[str, Any]:
    """Which files a row came from: its kind, every checkpoint it reads, their content hash."""
    files = src.checkpoint_files()
    return {
        "row": src.name,
        "kind": src.kind,
        "files": [str(Path(f).resolve()) for f in files],
        "fingerprint": src.fingerprint,
        **({"run": src.run_record()} if src.run_record() else {}),
    }


def evaluate(cfg: DictConfig, extra_rows: Callable[[list], list] | None = None) -> dict[str, Any]:
    """Score every row of ``cfg`` and write the report (the module's pipeline); returns run.json's content.

    ``extra_rows(checkpoint_rows)`` returns further rows (sources) a study scores beside the
    checkpoints, e.g. a lookup table or the checkpoint with its slices replaced by the truth."""
    from surrogates.cpu_kernels import process_setting

    options = EvalOptions.from_config(cfg.eval)
    # before the rows' fingerprints are taken, and inherited by the worker processes
    with process_setting(options.cpu_kernels):
        return _evaluate(cfg, options, extra_rows)


def _inference_context(ev: EvalOptions, run_records: dict[str, dict], angles) -> dict:
    """What the report says of the field rows' inference settings: one set when every row ran
    the same (``rows`` empty), else each row's with where it came from."""
    settings = {
        json.dumps(
            {k: list(v) if isinstance(v, tuple) else v for k, v in r.items() if k != "slice_ckpt"}, sort_keys=True
        )
        for r in run_records.values()
    }
    common = next(iter(run_records.values()), None) if len(settings) == 1 else None
    base = dict(common) if common else ev.inference.as_record()
    planes = (
        sorted({n for r in run_records.values() for n in r.get("symmetry", ())})
        if run_records
        else list(base["symmetry"])
    )
    return {
        **base,
        "symmetry": tuple(base.get("symmetry", ())),
        "symmetry_applied": _mirrors_applied(planes, angles),
        "rows": {} if common or not run_records else run_records,
    }


def _mirrors_applied(symmetry, angles) -> dict[str, int]:
    """Per mirror plane, how many of the scored conditions' headings it holds at."""
    return {name: int(sum(applies(name, a) for a in angles)) for name in symmetry}


def _evaluate(cfg: DictConfig, options: EvalOptions, extra_rows=None) -> dict[str, Any]:
    t_start = time.perf_counter()
    ev, warning = options.resolved()
    if warning:
        log.warning(warning)
    if cfg.build_if_missing:
        ensure_synthetic(cfg.dataset, int(cfg.resolution))
    ds = load_dataset(cfg.dataset)
    sources, field_sources = _rows(cfg, ev, extra_rows)
    planes_of = {s.name: s.run_record() for s in field_sources if s.run_record()}
    fid, fid_status = _fid_encoder(cfg.fid_encoder)
    settings = _benchmark_settings(cfg, ev, fid)
    # which conditions each checkpoint has seen: the headline is on those none of them saw
    plan = plan_conditions(ev, ds, provenances(sources), bool(field_sources), str(cfg.dataset))
    for line in plan.warnings:
        log.warning(line)
    _check_mirror_planes(cfg, ev, ds, plan, field_sources)
    run_dir = Path(ev.run_dir)
    _log_plan(plan, sources)
    stats = run_benchmark(
        settings,
        sources,
        run_dir / "cache",
        plan.todo,
        plan.reconstruction,
        n_jobs=ev.n_jobs,
        progress=ev.progress,
        comparison_indices=plan.comparison_only,
    )
    result = _result(run_dir, stats, sources, plan)
    if plan.shard:
        print(
            f"shard {ev.shard}: {len(plan.todo)} conditions cached under {run_dir / 'cache'}; "
            "run again without eval.shard to write the tables"
        )
        return result
    return _report(cfg, ev, ds, settings, sources, plan, fid_status, result, t_start, planes_of)


def _benchmark_settings(cfg: DictConfig, ev: EvalOptions, fid) -> BenchmarkSettings:
    return BenchmarkSettings(
        dataset=str(cfg.dataset),
        n_starts=ev.n_starts,
        seed=ev.seed,
        wake_radius_m=ev.wake_radius_m,
        data_range=ev.data_range,
        paper_heuristic=ev.paper_heuristic,
        fid_encoder=fid,
        lpips_net=ev.lpips_net,
        tie_break_samples=ev.tie_break_samples,
        device=ev.device,
    )


def _check_mirror_planes(cfg: DictConfig, ev: EvalOptions, ds, plan, field_sources) -> None:
    """Refuse a mirror plane the flow does not have. The symmetry is a property of the body and the
    physics: read off the solid mask and the checkpoints' training fields (or, for checkpoints
    trained elsewhere, any condition not scored here), never off the conditions being scored."""
    planes = tuple(sorted({n for s in field_sources for n in s.mirror_planes()}))
    if not planes:
        return
    where = "eval.symmetry" if ev.symmetry is not None else "symmetry of a checkpoint inference.json"
    witnesses = _symmetry_witnesses(plan.splits, plan.plan, cfg.dataset)
    check_symmetry(ds.solid, ds.velocity, ds.speed, ds.angle, witnesses, planes, f"{cfg.dataset} ({where})")


def _log_plan(plan, sources) -> None:
    log.info(
        "evaluating %d conditions (%d %s, %d %s for comparison, %d reconstruction) with planners current, cfd%s",
        len(plan.todo),
        len(plan.plan),
        plan.conditions,
        len(plan.compare),
        plan.compare_split,
        len(plan.reconstruction),
        "".join(f", {s.name}" for s in sources),
    )


def _result(run_dir: Path, stats: dict, sources, plan) -> dict[str, Any]:
    return {
        "run_dir": str(run_dir),
        "benchmark": stats,
        "sources": [s.name for s in sources],
        "conditions": plan.conditions,
        "n_conditions": {
            "planned": len(plan.plan),
            "comparison": len(plan.compare),
            "comparison_split": plan.compare_split,
            "reconstruction": len(plan.reconstruction),
        },
    }


def _rows(cfg: DictConfig, ev: EvalOptions, extra_rows) -> tuple[list, list]:
    """Every row of the run (checkpoints, a study's extra rows, ensembles, path approximators)
    and those of them that predict fields."""
    default_slice = str(cfg.default_slice_ckpt)
    sources = checkpoint_sources(cfg.ckpt, cfg.slice_ckpt, ev.row_inference, default_slice)
    if extra_rows is not None:
        sources += list(extra_rows(list(sources)))
    sources += ensemble_sources(cfg.ensemble, cfg.slice_ckpt or default_slice, ev.inference)
    field_sources = list(sources)
    for name, path in (cfg.path_nn or {}).items():
        if path:
            sources.append(PathNNSource(check_name(name, f"path_nn.{name}"), str(path)))
    check_unique([s.name for s in sources], "ckpt, ensemble and path_nn rows")
    return sources, field_sources


def _fid_encoder(fid) -> tuple[str | None, str]:
    """The Frechet-distance encoder's path (None when off or missing) and its status line."""
    if not fid:
        return None, "off (fid_encoder=null)"
    if not Path(fid).is_file():
        return None, f"missing ({fid} not found; train one with python train.py model=fid_encoder)"
    load_module(fid, expect="FIDEncoderModule", role="fid_encoder")  # the wrong kind fails here, named
    return str(fid), "loaded"


def _report(
    cfg,
    ev: EvalOptions,
    ds,
    settings,
    sources,
    plan: ConditionPlan,
    fid_status: str,
    result: dict,
    t_start: float,
    run_records: dict[str, dict],
) -> dict:
    """Load the scored records, write the report into a staged folder that replaces the old one whole."""
    label = "+".join(s.name for s in sources) or "baselines"
    if len(label) > 100:  # a sweep: keep the folder name short, and stable for the same rows
        label = f"{len(sources)}_rows_{hashlib.sha1(label.encode()).hexdigest()[:8]}"
    report = Path(ev.run_dir) / "report" / label
    records = [
        replace(r, split=plan.split_of(r.planner, r.index))
        for r in load_records(
            settings, sources, Path(ev.run_dir) / "cache", plan.scored, plan.reconstruction, plan.comparison_only
        )
    ]
    result["dataset"] = {
        "path": str(Path(cfg.dataset).resolve()),
        "source": ds.source,
        "sha1": file_fingerprint(cfg.dataset),
    }
    result["rows"] = [row_provenance(s) for s in sources]
    context = ReportContext(
        conditions=plan.conditions,
        compare_split=plan.compare_split,
        reconstruction_conditions=plan.reconstruction_label,
        splits=describe(plan.splits[plan.plan]),
        n_starts=settings.n_starts,
        tie_break_samples=settings.tie_break_samples,
        hardware=hardware_name(ev.device),
        rows=tuple(result["rows"]),
        dataset_sha1=result["dataset"]["sha1"],
        fid_status=fid_status,
        inference=_inference_context(ev, run_records, ds.angle[plan.plan]),
        warnings=plan.warnings,
    )
    with staged_folder(report) as stage:
        result.update(write_report(ev, ds, settings, sources, records, plan.plan, plan.compare, stage, context))
        result["report"] = str(report)
        result["wall_seconds"] = time.perf_counter() - t_start
        (stage / "run.json").write_text(
            json.dumps({k: v for k, v in result.items() if k != "tables"}, indent=2, default=str)
        )
    print(f"report: {report}")
    return result


def _symmetry_witnesses(splits: np.ndarray, scored: np.ndarray, dataset) -> np.ndarray:
    """Conditions whose truth may show a symmetry: the training ones, else any not scored."""
    train = np.flatnonzero(splits == "train")
    if len(train):
        return train
    rest = np.setdiff1d(np.arange(len(splits)), scored)
    if not len(rest):
        raise ValueError(
            f"{dataset} (eval.symmetry): every condition is scored here and none was trained "
            "on, so none can show the symmetry without reading a scored truth; "
            "expected a dataset holding conditions outside eval.conditions/eval.speeds/eval.angles"
        )
    return rest
