"""Run ``evaluate.py``'s benchmark and report with a study's extra rows beside a checkpoint."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence


def evaluate_with_rows(
    rows: Callable,
    dataset: str,
    resolution: int,
    checkpoint: str,
    run_name: str,
    conditions: str,
    n_jobs: int,
    extra: Sequence[str] = (),
) -> str:
    """Score ``checkpoint`` and the rows ``rows(checkpoint_rows)`` returns (passed to
    :func:`evaluation.run.evaluate`, nothing patched) on ``conditions`` of ``dataset`` at ``resolution``^3: 36 starts,
    3 random tie-breaks, no comparison set, no paper heuristic, no path approximators; ``extra``
    are further evaluate overrides. Returns the report's headline with intervals (markdown)."""
    from surrogates.config import compose_cfg

    from evaluation.run import evaluate

    overrides = [
        f"dataset={dataset}",
        f"resolution={int(resolution)}",
        f"ckpt=[{checkpoint}]",
        f"eval.run_name={run_name}",
        f"eval.conditions={conditions}",
        "eval.compare_train=false",
        "eval.paper_heuristic=false",
        "eval.tie_break_samples=3",
        "path_nn.current_nn=null",
        "path_nn.cfd_nn=null",
        "eval.progress=false",
        f"eval.n_jobs={int(n_jobs)}",
        *extra,
    ]
    result = evaluate(compose_cfg("evaluate", overrides), extra_rows=rows)
    return (Path(result["report"]) / "tables" / "headline_intervals.md").read_text()
