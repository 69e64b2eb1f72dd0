"""The report of one evaluation: tables, figures, the timing table and summary.md, from records."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evaluation.report.bins import Bins
from evaluation.report.summary_text import inference_text, paper_comparison
from evaluation.score.sources import FIELD

CONDITION_LABELS = {
    "test": "held-out (test and unseen) conditions",
    "train": "TRAINING conditions (seen by the checkpoints in training: not a generalisation score)",
    "val": "validation conditions (used for checkpoint selection in training)",
    "all": "ALL conditions, training ones included (per-trajectory rows carry their split)",
}


def training_runs(sources) -> dict[str, str]:
    """{row: its training run}: a checkpoint under a run's ``checkpoints/`` folder belongs to that
    run (outputs/train/<model>/<run id>/checkpoints/); any other file, and an ensemble, is its own."""
    out = {}
    for s in sources:
        p = s.training_file()
        if p:
            parent = Path(p).resolve().parent
            out[s.name] = str(parent.parent) if parent.name == "checkpoints" else str(Path(p).resolve())
    return out


@dataclass(frozen=True)
class ReportContext:
    """What the report says of the run beside its tables: the condition sets (``conditions``,
    ``compare_split``, ``reconstruction_conditions``, ``splits`` described), the starts and
    tie-breaks, the hardware, the rows' files (``rows``: run.json's) and the dataset's hash, the
    Frechet-distance status, the field rows' inference settings (``inference``) and warnings."""

    conditions: str = "test"
    compare_split: str = "train"
    reconstruction_conditions: str = "held-out"
    splits: str = ""
    n_starts: int = 36
    tie_break_samples: int = 1
    hardware: str = "this machine"
    rows: tuple = ()
    dataset_sha1: str = "?"
    fid_status: str = ""
    inference: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


def write_report(
    ev, ds, settings, sources, records, plan_idx, compare_idx, report: Path, context: ReportContext = ReportContext()
) -> dict[str, Any]:
    """The tables, figures and report.md of a scored run into ``report``; ``ev`` the run's
    :class:`~evaluation.score.options.EvalOptions` (device resolved)."""
    from evaluation.report import figures as plots
    from evaluation.report.aggregate import Aggregate
    from evaluation.report.examples import example_trajectories
    from evaluation.report.reconstruction_vs_utility import utility_table
    from evaluation.report.table import write_rows_csv
    from evaluation.report.tables import (
        METRIC_LABELS,
        METRICS,
        benefit_table,
        collision_table,
        headline_table,
        metric_table,
        optimality_gap_table,
        split_benefit_table,
        tie_break_table,
        trajectory_rows,
    )

    bins = Bins.of(ev.speed_edges, ev.angle_edges)
    plan_set = set(int(i) for i in plan_idx)
    plan_records = [r for r in records if r.index in plan_set]
    agg = Aggregate(plan_records, bins)
    tables = {}
    for m in METRICS + ("search_seconds",):
        tables[f"table_{m}"] = metric_table(agg, m)
    tables["table_benefit_recovered"] = benefit_table(agg)
    tables["headline"] = headline_table(agg)
    groups = {"held-out" if context.conditions == "test" else context.conditions: agg}
    if len(compare_idx):
        comp_set = set(int(i) for i in compare_idx)
        label = {"train": "training", "val": "in-distribution (val)"}[context.compare_split]
        groups[label] = Aggregate([r for r in records if r.index in comp_set], bins)
    if agg.surrogates():
        tables["headline_benefit"] = split_benefit_table(groups)
        from evaluation.report.headline import headline_interval_table, paired_difference_table

        first = next(iter(groups))
        n_boot = ev.bootstrap
        val = groups.get("in-distribution (val)")  # eval.compare_split=val: the calibration conditions
        trust = {}
        if val is not None:
            from evaluation.report.trust import calibrated_trust, trust_table

            trust = calibrated_trust(val, agg)
            if trust:
                tables["table_trust"] = trust_table(agg, trust)
        tables["headline_intervals"] = headline_interval_table(agg, first, n_boot, trust=trust)
        paired = paired_difference_table(agg, first, n_boot)
        if paired is not None:
            tables["table_paired_differences"] = paired
        from evaluation.report.uncertainty import uncertainty_bin_table, uncertainty_table

        unc = uncertainty_table(agg, first, n_boot)
        if unc is not None:
            tables["table_ensemble_uncertainty"] = unc
            tables["table_ensemble_uncertainty_bins"] = uncertainty_bin_table(agg, first, n_boot)
        if val is not None:
            # the same table on the calibration conditions: an ensemble row is chosen on these,
            # so its held-out Spearman is read after the choice, not used to make it
            unc_val = uncertainty_table(val, "validation (selection)", n_boot)
            if unc_val is not None:
                tables["table_ensemble_uncertainty_val"] = unc_val
        from evaluation.report.regret_tail import regret_tail_table

        tail = regret_tail_table(agg, first, n_boot)
        if tail is not None:
            tables["table_regret_tail"] = tail
        if val is not None:
            from evaluation.report.uncertainty import calibrated_coverage_table

            cal = calibrated_coverage_table(val, agg, n_boot=n_boot)
            if cal is not None:
                tables["table_calibrated_coverage"] = cal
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
    field_rows = [s.name for s in sources if s.kind == FIELD]
    if field_rows:
        ut, corr, summaries, per, found, diff = utility_table(
            records,
            agg,
            field_rows,
            ev.bootstrap,
            training_runs(sources),
            label=next(iter(groups)),
            recon_label=context.reconstruction_conditions,
        )
        if diff is not None:
            tables["table_metric_differences"] = diff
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
        plots.utility_scatter(summaries, figs / "reconstruction_vs_utility.png", label=next(iter(groups)))
        if len(summaries) >= 3:
            plots.correlation_scatters(
                summaries, [c for c in found if c.method == "spearman"], figs / "correlation", label=next(iter(groups))
            )
    example_trajectories(ds, plan_records, sources, ev.examples, figs, plan_idx)
    from evaluation.report.timing import report_timing

    timing = report_timing(ds, sources, ev.timing_repeats, ev.device, settings.n_starts, settings.seed)
    timing.write(report / "tables", "table_timing")
    tables["table_timing"] = timing
    _summary_md(report, tables, summaries, len(plan_idx), ds, paper_comparison(agg), context, len(compare_idx))
    return {"tables": {k: v.rows for k, v in tables.items()}, "summaries": summaries}


def _summary_md(
    report: Path,
    tables: dict,
    summaries: list[dict],
    n_plan: int,
    ds,
    comparison: str = "",
    context: ReportContext = ReportContext(),
    n_compare: int = 0,
) -> None:
    chosen = context.conditions
    lines = (
        [
            "# wakeplan evaluation report",
            "",
            f"Dataset: `{ds.path}` (source `{ds.source}`, planning grid {ds.resolution}^3, "
            f"{ds.n_conditions} conditions). "
            f"Tables are on **{CONDITION_LABELS.get(chosen, chosen)}**: {n_plan} conditions "
            f"({context.splits}) x {context.n_starts} seeded starts on the face x = R-1, the "
            "same starts for every planner"
            + (
                f"; the side-by-side headline adds {n_compare} "
                + (
                    "training "
                    if context.compare_split == "train"
                    else "in-distribution validation (never trained on) "
                )
                + "conditions."
                if n_compare
                else "."
            )
            + f" Measured on {context.hardware}."
            + inference_text(context.inference),
            "",
        ]
        + [line for w in context.warnings for line in (f"**Warning:** {w}.", "")]
        + [
            "Definitions (docs/evaluation.md in the repository has them in full): planners "
            "differ only in the field they plan on: "
            "`current` (every traversable voxel at the volume-mean speed; equal-cost paths "
            "broken by the geometric tie-break, "
            "closest to the straight start-goal segment), `cfd` (the ground truth: the exact "
            "optimum, no collision-free path "
            "from the same start costs less) and one per surrogate checkpoint. Every path is "
            "scored on the ground truth: energy "
            "= sum of drag x step length (J), length (m), high-velocity cells (path nodes at "
            "or above median + std of the true "
            "field), turbulent cells (steps changing v by at least 0.5 % of U). "
            "Path-approximator trajectories are rasterised "
            "into 26-connected voxel paths and scored the same way; one entering a hull "
            "voxel or leaving the domain is a "
            "collision, counted and left out of every mean.",
            "",
            "Benefit recovered = (M_current - M_surrogate) / (M_current - M_cfd), for energy "
            "and high-velocity cells only: 100 % "
            "means the surrogate planned as well as knowing the true field, 0 % no better "
            "than the uniform current. It is n/a "
            "where CFD does not improve on current, or its benefit is within 2 standard "
            "errors of the paired start-to-start "
            + (
                "differences or within the spread of current over random tie-breaks."
                if context.tie_break_samples
                else "differences (eval.tie_break_samples=0: the tie-break spread of current was not "
                "measured, so that rule is off)."
            ),
            "",
        ]
    )
    if ds.source.startswith("synthetic"):
        lines += ["**These fields are synthetic wakes, a stand-in for RANS, not CFD.**", ""]
    if chosen != "test":
        lines += [f"**Scored on {CONDITION_LABELS.get(chosen, chosen)}, as asked (eval.conditions={chosen}).**", ""]
    if comparison:
        lines += [comparison, ""]
    for stem in (
        "headline_intervals",
        "headline_benefit",
        "table_paired_differences",
        "table_ensemble_uncertainty",
        "table_ensemble_uncertainty_bins",
        "table_ensemble_uncertainty_val",
        "table_calibrated_coverage",
        "table_trust",
        "table_regret_tail",
        "headline",
        "table_benefit_recovered",
        "table_tie_break_spread",
        "table_collisions",
        "table_reconstruction_vs_utility",
        "table_correlation",
        "table_metric_differences",
        "table_correlation_per_condition",
        "table_energy_j",
        "table_high_velocity_cells",
        "table_length_m",
        "table_turbulent_cells",
        "table_search_seconds",
        "table_paper_astar_gap",
        "table_timing",
    ):
        if stem in tables:
            lines += [tables[stem].to_markdown(), ""]
    lpips_reason = next((s.get("lpips_reason") for s in summaries if s.get("lpips_reason")), "")
    if lpips_reason:
        lines += [f"LPIPS: unavailable ({lpips_reason}).", ""]
    if summaries and all(np.isnan(s["fd"]) for s in summaries):
        n_rec = max((int(s.get("n_conditions", 0)) for s in summaries), default=0)
        status = context.fid_status
        if status == "loaded" and n_rec < 2:
            why = f"the Frechet distance needs at least 2 held-out reconstruction conditions, this run has {n_rec}"
        elif status == "loaded":
            why = "the encoder's features were not computed for every reconstruction condition"
        else:
            why = f"FID encoder {status}"
        lines += [f"Frechet distance: unavailable ({why}).", ""]
    if context.rows:
        lines += [f"Rows and the files they came from (dataset sha1 {context.dataset_sha1}):", ""]
        lines += [
            f"- `{r['row']}` ({r['kind']}): "
            + ", ".join(f"`{f}`" for f in r["files"])
            + f", fingerprint `{r['fingerprint']}`"
            for r in context.rows
        ]
        lines += [""]
    lines += [
        "Figures: `figures/` (metric maps over speed x angle, example trajectories, reconstruction vs utility). "
        "One row per trajectory, with its condition's split and collision flag: "
        "`trajectories.csv`. Tables as CSV, Markdown and LaTeX: `tables/`.",
        "",
    ]
    (report / "summary.md").write_text("\n".join(lines))
