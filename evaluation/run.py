"""``evaluate(cfg)``: the plain function behind ``evaluate.py``.

Scores every checkpoint twice (reconstruction on held-out conditions; planning benefit over the
benchmark conditions) and writes the tables, plots and a summary into the run directory.
"""

from __future__ import annotations

import glob
import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, ListConfig

from .benchmark import BenchmarkSettings, load_records, run_benchmark
from surrogates.atomic import staged_folder

from .bins import Bins
from .sources import CheckpointSource, PathNNSource

log = logging.getLogger(__name__)


def _as_list(x) -> list[str]:
    if x is None:
        return []
    if isinstance(x, (list, tuple, ListConfig)):
        return [str(v) for v in x]
    return [s for s in str(x).split(",") if s]


def checkpoint_sources(ckpt, slice_ckpt: str, device: str = "cpu") -> list[CheckpointSource]:
    """3D checkpoints from paths or globs, each paired with the slice model; names from the
    checkpoint's model name, made unique with the file stem when needed."""
    from surrogates.checkpoints import read_checkpoint

    paths: list[str] = []
    for pat in _as_list(ckpt):
        hits = sorted(glob.glob(pat))
        if not hits:
            raise FileNotFoundError(f"ckpt: {pat!r} matches no checkpoint file")
        paths += [h for h in hits if h not in paths]
    if paths and not Path(slice_ckpt).is_file():
        raise FileNotFoundError(f"slice_ckpt: {slice_ckpt} not found; train it with python train.py model=slice2d")
    names = []
    for p in paths:
        hp = read_checkpoint(p).get("hyper_parameters", {})
        names.append(str(hp.get("name", Path(p).parent.name)))
    # unique names that do not depend on which other checkpoints are evaluated alongside: the
    # model name alone when it is unique, else with the file stem, and with the run folder
    # (outputs/train/<model>/<time>/checkpoints/<stem>.ckpt) when one model has several runs
    runs = {n: {Path(p).resolve().parent.parent for p, m in zip(paths, names) if m == n} for n in set(names)}
    full = []
    for p, n in zip(paths, names):
        if names.count(n) == 1:
            full.append(n)
        elif len(runs[n]) == 1:
            full.append(f"{n}_{Path(p).stem}")
        else:
            full.append(f"{n}_{Path(p).resolve().parent.parent.name}_{Path(p).stem}")
    return [CheckpointSource(n, slice_ckpt, p, device) for n, p in zip(full, paths)]


def select_conditions(speed: np.ndarray, angle: np.ndarray, speeds: str | None, angles: str | None) -> np.ndarray:
    """Indices whose speed and angle lie on the given LO:HI:STEP lattices (None: all)."""
    from surrogates.data.synthetic import parse_range

    keep = np.ones(len(speed), bool)
    if speeds:
        keep &= np.isclose(speed[:, None], parse_range(speeds, "eval.speeds")[None, :], atol=1e-4).any(1)
    if angles:
        keep &= np.isclose(angle[:, None], parse_range(angles, "eval.angles")[None, :], atol=1e-4).any(1)
    if not keep.any():
        raise ValueError(f"eval.speeds={speeds!r}, eval.angles={angles!r}: no condition of the dataset matches")
    return np.flatnonzero(keep)


def parse_shard(shard: str | None, n: int) -> slice | None:
    if not shard:
        return None
    try:
        i, k = (int(v) for v in str(shard).split("/"))
        assert 0 <= i < k
    except Exception:
        raise ValueError(f"eval.shard: expected 'i/n' with 0 <= i < n, got {shard!r}") from None
    return slice(i, None, k)


CONDITION_LABELS = {
    "test": "held-out (test and unseen) conditions",
    "train": "TRAINING conditions (seen by the checkpoints in training: not a generalisation score)",
    "val": "validation conditions (used for checkpoint selection in training)",
    "all": "ALL conditions, training ones included (per-trajectory rows carry their split)",
}


def _whole(ev, key: str, minimum: int, what: str) -> int:
    v = ev.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ValueError(f"eval.{key}={v!r}: expected a whole number >= {minimum} ({what})")
    return v


def check_eval_options(ev) -> None:
    """Options that would otherwise fail deep in numpy or the planner, or silently drop a table."""
    _whole(ev, "n_starts", 1, "start positions per condition")
    _whole(ev, "tie_break_samples", 0, "random tie-breaks of current; 0 drops the noise-floor table and rule")
    _whole(ev, "n_jobs", 1, "worker processes")
    _whole(ev, "timing_repeats", 1, "repeats of the timing runs")
    _whole(ev, "bootstrap", 0, "bootstrap resamples")
    for key in ("wake_radius_m", "data_range"):
        v = ev.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ValueError(f"eval.{key}={v!r}: expected a positive number")


def resolve_device(device) -> str:
    """``eval.device``: cpu, cuda, cuda:N or auto (a GPU when one is visible, else the CPU)."""
    import torch

    d = str(device)
    if d == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if d == "cpu":
        return d
    if d == "cuda" or (d.startswith("cuda:") and d[5:].isdigit()):
        if not torch.cuda.is_available():
            raise ValueError(f"eval.device={d}: no CUDA device is visible here (torch.cuda.is_available() is False); use eval.device=cpu or auto")
        if d != "cuda" and int(d[5:]) >= torch.cuda.device_count():
            raise ValueError(f"eval.device={d}: only {torch.cuda.device_count()} CUDA device(s) visible")
        return d
    raise ValueError(f"eval.device={d!r}: expected cpu, cuda, cuda:N or auto")


def provenances(sources) -> dict[str, list]:
    """{planner name: the Provenance of every checkpoint it uses} for the checkpoint rows."""
    from .conditions import Provenance

    cache: dict[str, Provenance] = {}
    get = lambda p: cache.setdefault(str(p), Provenance.of(p))  # noqa: E731
    out = {}
    for s in sources:
        if isinstance(s, CheckpointSource):
            out[s.name] = [get(s.slice_ckpt), get(s.volume_ckpt)]
        elif isinstance(s, PathNNSource):
            out[s.name] = [get(s.ckpt)]
    return out


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    from surrogates.data import load_dataset
    from surrogates.data.build import ensure_synthetic

    from .conditions import HELD_OUT, condition_splits, describe, select_split
    from .timing import hardware_name

    t_start = time.perf_counter()
    ev = cfg.eval
    check_eval_options(ev)
    ev.device = resolve_device(ev.get("device", "cpu"))
    if cfg.get("build_if_missing", True):
        ensure_synthetic(cfg.dataset, int(cfg.resolution))
    ds = load_dataset(cfg.dataset)
    sources = checkpoint_sources(cfg.get("ckpt"), cfg.slice_ckpt, ev.device)
    field_sources = list(sources)
    for name, path in (cfg.get("path_nn") or {}).items():
        if path:
            sources.append(PathNNSource(str(name), str(path)))
    fid = cfg.get("fid_encoder")
    fid_status = "off (fid_encoder=null)" if not fid else f"missing ({fid} not found; train one with python train.py model=fid_encoder)" if not Path(fid).is_file() else "loaded"
    if fid and Path(fid).is_file():
        from surrogates.checkpoints import load_module

        load_module(fid, expect="FIDEncoderModule", role="fid_encoder")  # the wrong kind fails here, named
    fid = fid if fid and Path(fid).is_file() else None
    settings = BenchmarkSettings(
        dataset=str(cfg.dataset),
        n_starts=int(ev.n_starts),
        seed=int(ev.seed),
        wake_radius_m=float(ev.wake_radius_m),
        data_range=float(ev.data_range),
        paper_heuristic=bool(ev.paper_heuristic),
        fid_encoder=fid,
        lpips_net=str(ev.lpips_net),
        tie_break_samples=int(ev.tie_break_samples),
    )
    # which conditions each checkpoint has seen: the headline is on those none of them saw
    provs = provenances(sources)
    every = list({p.path: p for ps in provs.values() for p in ps}.values())
    splits = condition_splits(every, ds.source, ds.speed, ds.angle)
    planner_splits = {name: condition_splits(ps, ds.source, ds.speed, ds.angle) for name, ps in provs.items()}
    chosen = str(ev.get("conditions", "test"))
    sel = select_conditions(ds.speed, ds.angle, ev.get("speeds"), ev.get("angles"))
    plan_idx = sel[select_split(splits[sel], chosen)]
    if not len(plan_idx):
        raise ValueError(
            f"eval.conditions={chosen}: none of the {len(sel)} selected conditions of {cfg.dataset} qualifies "
            f"(for the evaluated checkpoints together they are {describe(splits[sel])}); "
            "pick other eval.speeds/eval.angles, checkpoints trained with a held-out split, or eval.conditions=all to score training conditions, labelled as such"
        )
    compare_idx = np.array([], int)
    compare_split = str(ev.get("compare_split", "train"))
    if compare_split not in ("train", "val"):
        raise ValueError(f"eval.compare_split: expected train or val, got {compare_split!r}")
    if bool(ev.get("compare_train", True)) and chosen != compare_split and every:
        compare_idx = sel[splits[sel] == compare_split]
        compare_idx = np.setdiff1d(compare_idx, plan_idx)
        cap = ev.get("compare_max")
        if cap and len(compare_idx) > int(cap):  # thinned evenly over the condition grid
            compare_idx = compare_idx[np.linspace(0, len(compare_idx) - 1, int(cap)).round().astype(int)]
    recon_idx = sel[np.isin(splits[sel], HELD_OUT)] if field_sources else np.array([], int)
    all_idx = np.union1d(np.union1d(plan_idx, recon_idx), compare_idx).astype(int)
    run_dir = Path(ev.run_dir)
    cache = run_dir / "cache"
    shard = parse_shard(ev.get("shard"), len(all_idx))
    todo = all_idx[shard] if shard else all_idx
    log.info("evaluating %d conditions (%d %s, %d " + compare_split + " for comparison, %d reconstruction) with planners current, cfd%s", len(todo), len(plan_idx), chosen, len(compare_idx), len(recon_idx), "".join(f", {s.name}" for s in sources))
    stats = run_benchmark(settings, sources, cache, todo, recon_idx, n_jobs=int(ev.n_jobs), progress=bool(ev.progress))
    result = {"run_dir": str(run_dir), "benchmark": stats, "sources": [s.name for s in sources], "conditions": chosen, "n_conditions": {"planned": len(plan_idx), "training_comparison": len(compare_idx), "reconstruction": len(recon_idx)}}
    if shard:
        print(f"shard {ev.shard}: {len(todo)} conditions cached under {cache}; run again without eval.shard to write the tables")
        return result
    label = "+".join(s.name for s in sources) or "baselines"
    if len(label) > 100:  # a sweep: keep the folder name short, and stable for the same rows
        import hashlib

        label = f"{len(sources)}_rows_{hashlib.sha1(label.encode()).hexdigest()[:8]}"
    report = run_dir / "report" / label
    records = load_records(settings, sources, cache, all_idx, recon_idx)
    for r in records:
        r["split"] = str(planner_splits.get(r["planner"], splits)[r["index"]])
    context = {"conditions": chosen, "compare_split": compare_split, "splits": describe(splits[plan_idx]), "fid_status": fid_status, "hardware": hardware_name(ev.device), "n_starts": settings.n_starts, "tie_break_samples": settings.tie_break_samples}
    with staged_folder(report) as stage:
        result.update(write_report(cfg, ds, settings, sources, records, plan_idx, compare_idx, stage, context))
        result["report"] = str(report)
        result["wall_seconds"] = time.perf_counter() - t_start
        (stage / "run.json").write_text(json.dumps({k: v for k, v in result.items() if k != "tables"}, indent=2, default=str))
    print(f"report: {report}")
    return result


def write_report(cfg, ds, settings, sources, records, plan_idx, compare_idx, report: Path, context: dict | None = None) -> dict[str, Any]:
    from . import plots
    from .tables import METRIC_LABELS, METRICS, Aggregate, benefit_table, collision_table, headline_table, metric_table, optimality_gap_table, split_benefit_table, surrogate_names, tie_break_table, trajectory_rows, write_rows_csv
    from .utility import utility_table

    context = context or {}
    ev = cfg.eval
    bins = Bins(tuple(ev.speed_edges), tuple(ev.angle_edges))
    plan_set = set(int(i) for i in plan_idx)
    plan_records = [r for r in records if r["index"] in plan_set]
    agg = Aggregate(plan_records, bins)
    tables = {}
    for m in METRICS + ("search_seconds",):
        tables[f"table_{m}"] = metric_table(agg, m)
    tables["table_benefit_recovered"] = benefit_table(agg)
    tables["headline"] = headline_table(agg)
    groups = {"held-out" if context.get("conditions", "test") == "test" else context.get("conditions", "selected"): agg}
    if len(compare_idx):
        comp_set = set(int(i) for i in compare_idx)
        label = {"train": "training", "val": "in-distribution (val)"}[context.get("compare_split", "train")]
        groups[label] = Aggregate([r for r in records if r["index"] in comp_set], bins)
    if surrogate_names(agg):
        tables["headline_benefit"] = split_benefit_table(groups)
    tb = tie_break_table(agg)
    if tb is not None:
        tables["table_tie_break_spread"] = tb
    gap = optimality_gap_table(agg)
    if gap is not None:
        tables["table_paper_astar_gap"] = gap
    coll = collision_table(agg)
    if coll is not None:
        tables["table_collisions"] = coll
    summaries = []
    if any(isinstance(s, CheckpointSource) for s in sources):
        ut, corr, summaries, per, found = utility_table(records, agg, [s.name for s in sources if isinstance(s, CheckpointSource)], int(ev.get("bootstrap", 1000)))
        tables["table_reconstruction_vs_utility"] = ut
        tables["table_correlation"] = corr
        if per is not None:
            tables["table_correlation_per_condition"] = per
    for stem, t in tables.items():
        t.write(report / "tables", stem)
    write_rows_csv(trajectory_rows(records if len(compare_idx) else plan_records), report / "trajectories.csv")

    figs = report / "figures"
    for m in ("energy_j", "length_m", "high_velocity_cells"):
        plots.metric_maps(agg, m, METRIC_LABELS[m], figs / f"map_{m}.png")
    if summaries:
        plots.utility_scatter(summaries, figs / "reconstruction_vs_utility.png")
        if len(summaries) >= 3:
            plots.correlation_scatters(summaries, [c for c in found if c.method == "spearman"], figs / "correlation")
    _example_trajectories(ds, settings, sources, ev, figs, plan_idx)
    timing = _timing(ds, sources, ev, settings)
    timing.write(report / "tables", "table_timing")
    tables["table_timing"] = timing
    _summary_md(report, tables, summaries, len(plan_idx), ds, paper_comparison(agg), context, len(compare_idx))
    return {"tables": {k: v.rows for k, v in tables.items()}, "summaries": summaries}


def _nearest(ds, speed, angle, among=None) -> int:
    """The condition nearest (speed, angle), among the indices ``among`` when given."""
    idx = np.arange(len(ds.speed)) if among is None or not len(among) else np.asarray(among, int)
    return int(idx[np.argmin((ds.speed[idx] - speed) ** 2 / 25 + (ds.angle[idx] - angle) ** 2 / 2500)])


def _example_trajectories(ds, settings, sources, ev, figs: Path, among=None) -> None:
    from planning import current_field, plan, sample_starts
    from planning.variants import condition_seed

    from . import plots

    for sp, an in ev.examples:
        i = _nearest(ds, sp, an, among)
        truth = ds.velocity[i]
        speed, angle = float(ds.speed[i]), float(ds.angle[i])
        starts = sample_starts(ds.solid, settings.n_starts, seed=condition_seed(speed, angle, settings.seed))[:6]
        fields = {"current": current_field(truth, ds.solid), "cfd": truth}
        for s in sources:
            if isinstance(s, CheckpointSource):
                fields[s.name] = s.predict(speed, angle, ds.resolution, truth, ds.solid)[0]
        paths = {n: plan(f, ds.solid, ds.goal_index, starts, ds.voxel_m).paths for n, f in fields.items()}
        for s in sources:
            if isinstance(s, PathNNSource):
                from surrogates.path_nn import voxel_to_metres

                from planning import rasterize_waypoints

                ways, _ = s.trajectories(speed, angle, voxel_to_metres(starts, ds.origin_m, ds.voxel_m), voxel_to_metres(ds.goal_index, ds.origin_m, ds.voxel_m))
                paths[s.name] = [rasterize_waypoints(w, ds.origin_m, ds.voxel_m, ds.solid.shape, st, ds.goal_index).path for w, st in zip(ways, starts)]
        plots.trajectory_figure(truth, ds.solid, paths, f"U = {speed:.1f} m/s, theta = {angle:.0f} deg, 6 of the 36 starts", figs / f"trajectories_U{speed:.1f}_theta{angle:.0f}.png")
        _vtk_example(figs.parent / "vtk", f"U{speed:.1f}_theta{angle:.0f}", truth, ds, fields, paths)


def _vtk_example(folder: Path, stem: str, truth, ds, fields: dict, paths: dict) -> None:
    """ParaView files of one example condition: the truth with each surrogate's prediction and
    difference (.vti) and every row's paths (.vtp); skipped, with one log line, without VTK."""
    try:
        from surrogates.data.paraview import write_field_vti, write_paths_vtp
    except ImportError as exc:  # pragma: no cover - the extra is missing
        log.warning("no vtk/ folder: %s", exc)
        return
    try:
        write_paths_vtp(folder / f"paths_{stem}.vtp", paths, truth, ds.voxel_m, ds.origin_m)
        write_field_vti(folder / f"field_{stem}.vti", truth, ds.solid, ds.voxel_m, ds.origin_m)
        for name, f in fields.items():
            if name not in ("current", "cfd"):
                write_field_vti(folder / f"field_{stem}_{name}.vti", truth, ds.solid, ds.voxel_m, ds.origin_m, prediction=f)
    except ImportError as exc:
        log.warning("no vtk/ folder: %s", exc)


def _timing(ds, sources, ev, settings):
    from planning import sample_starts
    from planning.variants import condition_seed

    from .timing import timing_table

    i = _nearest(ds, 2.5, 20.0)
    speed, angle = float(ds.speed[i]), float(ds.angle[i])
    starts = sample_starts(ds.solid, settings.n_starts, seed=condition_seed(speed, angle, settings.seed))
    pipes = {}
    for s in sources:
        if isinstance(s, CheckpointSource):
            s.predict(speed, angle, ds.resolution, None, None)
            pipes[s.name] = s._pipe
    t = timing_table(pipes, ds.velocity[i], ds.solid, ds.goal_index, starts, ds.voxel_m, speed, angle, int(ev.timing_repeats), ev.device)
    from surrogates.path_nn import voxel_to_metres

    from .timing import median_time

    for s in sources:
        if isinstance(s, PathNNSource):
            st_m = voxel_to_metres(starts[:1], ds.origin_m, ds.voxel_m)
            g_m = voxel_to_metres(ds.goal_index, ds.origin_m, ds.voxel_m)
            med, mn = median_time(lambda: s.trajectories(speed, angle, st_m, g_m), int(ev.timing_repeats) * 20)
            t.rows.append(["path approximator, one trajectory (130 waypoints)", s.name, "metres (no grid)", med, mn])
    return t


def paper_comparison(agg) -> str:
    """Our headline beside the paper's (docs/evaluation.md), as Markdown."""
    from .tables import bin_benefit, pct, surrogate_names

    lines = ["**Against the paper** (paper: RANS CFD at 128^3; ours: this dataset)", "", "| quantity | paper | ours |", "|---|---|---|"]
    per_angle = []
    for ai in range(agg.bins.shape[1]):
        m = agg.bin_mask(None, ai)
        if m.any():
            per_angle.append((agg.bins.angle_label(ai), -pct(agg.values("cfd", "energy_j", m).mean(), agg.values("current", "energy_j", m).mean())))
    lines.append("| cfd vs current energy saving per angle bin | 7.1-7.3 % at 0-15 deg rising to 11.7-12.5 % at 45-50 deg (5.7-12.5 % over all bins) | " + ", ".join(f"{a}: {v:.1f} %" for a, v in per_angle) + " |")
    cells = list(agg.cells())
    def per_bin(metric):
        return [pct(agg.values("cfd", metric, m).mean(), agg.values("current", metric, m).mean()) for _, _, m in cells]
    hv, ln, tu = per_bin("high_velocity_cells"), per_bin("length_m"), per_bin("turbulent_cells")
    finite = lambda xs: [x for x in xs if np.isfinite(x)] or [float("nan")]  # noqa: E731
    lines.append(f"| high-velocity cells, cfd vs current | down by up to 77.8 % | {min(finite(hv)):+.1f} % to {max(finite(hv)):+.1f} % over bins |")
    lines.append(f"| path length, cfd vs current | +2 to +8.5 % | {min(finite(ln)):+.1f} % to {max(finite(ln)):+.1f} % |")
    lines.append(f"| turbulent cells, cfd vs current | +14 to +59 % | {min(finite(tu)):+.1f} % to {max(finite(tu)):+.1f} % |")
    hi = agg.bin_mask(agg.bins.shape[0] - 1, agg.bins.shape[1] - 1)
    for s in surrogate_names(agg):
        if not hi.any():
            break
        e = bin_benefit(agg, s, "energy_j", hi)
        h = bin_benefit(agg, s, "high_velocity_cells", hi)
        fmt = lambda b: f"{100 * b.value:.1f} %" if b.defined else f"undefined ({b.reason})"  # noqa: E731
        lines.append(f"| benefit recovered by {s} at {agg.bins.speed_label(agg.bins.shape[0] - 1)}, {agg.bins.angle_label(agg.bins.shape[1] - 1)} | 45-60 % (PatchGAN 44.9 %, 2D3DGAN-SA 47.1 % energy) | energy {fmt(e)}, high-velocity {fmt(h)} |")
    return "\n".join(lines) + "\n"


def _summary_md(report: Path, tables: dict, summaries: list[dict], n_plan: int, ds, comparison: str = "", context: dict | None = None, n_compare: int = 0) -> None:
    context = context or {}
    chosen = context.get("conditions", "test")
    lines = [
        "# wakeplan evaluation report",
        "",
        f"Dataset: `{ds.path}` (source `{ds.source}`, planning grid {ds.resolution}^3, {ds.n_conditions} conditions). "
        f"Tables are on **{CONDITION_LABELS.get(chosen, chosen)}**: {n_plan} conditions ({context.get('splits', '')}) x {context.get('n_starts', 36)} seeded starts on the face x = R-1, the same starts for every planner"
        + (f"; the side-by-side headline adds {n_compare} {'training' if context.get('compare_split', 'train') == 'train' else 'in-distribution validation (never trained on)'} conditions." if n_compare else ".")
        + f" Measured on {context.get('hardware', 'this machine')}.",
        "",
        "Definitions (docs/evaluation.md in the repository has them in full): planners differ only in the field they plan on: "
        "`current` (every traversable voxel at the volume-mean speed; equal-cost paths broken by the geometric tie-break, "
        "closest to the straight start-goal segment), `cfd` (the ground truth: the exact optimum, no collision-free path "
        "from the same start costs less) and one per surrogate checkpoint. Every path is scored on the ground truth: energy "
        "= sum of drag x step length (J), length (m), high-velocity cells (path nodes at or above median + std of the true "
        "field), turbulent cells (steps changing v by at least 0.5 % of U). Path-approximator trajectories are rasterised "
        "into 26-connected voxel paths and scored the same way; one entering a hull voxel or leaving the domain is a "
        "collision, counted and left out of every mean.",
        "",
        "Benefit recovered = (M_current - M_surrogate) / (M_current - M_cfd), for energy and high-velocity cells only: 100 % "
        "means the surrogate planned as well as knowing the true field, 0 % no better than the uniform current. It is n/a "
        "where CFD does not improve on current, or its benefit is within 2 standard errors of the paired start-to-start "
        + ("differences or within the spread of current over random tie-breaks." if context.get("tie_break_samples", 1) else "differences (eval.tie_break_samples=0: the tie-break spread of current was not measured, so that rule is off)."),
        "",
    ]
    if ds.source.startswith("synthetic"):
        lines += ["**These fields are synthetic wakes, a stand-in for RANS, not CFD.**", ""]
    if chosen != "test":
        lines += [f"**Scored on {CONDITION_LABELS.get(chosen, chosen)}, as asked (eval.conditions={chosen}).**", ""]
    if comparison:
        lines += [comparison, ""]
    for stem in ("headline_benefit", "headline", "table_benefit_recovered", "table_tie_break_spread", "table_collisions", "table_reconstruction_vs_utility", "table_correlation", "table_correlation_per_condition", "table_energy_j", "table_high_velocity_cells", "table_length_m", "table_turbulent_cells", "table_search_seconds", "table_paper_astar_gap", "table_timing"):
        if stem in tables:
            lines += [tables[stem].to_markdown(), ""]
    lpips_reason = next((s.get("lpips_reason") for s in summaries if s.get("lpips_reason")), "")
    if lpips_reason:
        lines += [f"LPIPS: unavailable ({lpips_reason}).", ""]
    if summaries and all(np.isnan(s["fd"]) for s in summaries):
        n_rec = max((int(s.get("n_conditions", 0)) for s in summaries), default=0)
        status = context.get("fid_status", "")
        if status == "loaded" and n_rec < 2:
            why = f"the Frechet distance needs at least 2 held-out reconstruction conditions, this run has {n_rec}"
        elif status == "loaded":
            why = "the encoder's features were not computed for every reconstruction condition"
        else:
            why = f"FID encoder {status}"
        lines += [f"Frechet distance: unavailable ({why}).", ""]
    lines += ["Figures: `figures/` (metric maps over speed x angle, example trajectories, reconstruction vs utility). "
              "One row per trajectory, with its condition's split and collision flag: `trajectories.csv`. Tables as CSV, Markdown and LaTeX: `tables/`.", ""]
    (report / "summary.md").write_text("\n".join(lines))
