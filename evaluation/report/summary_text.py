"""The summary's sentences of record: the comparison with the paper's numbers and what each row's
inference settings did to the scored fields."""

from __future__ import annotations

import numpy as np

from evaluation.report import paper


def paper_comparison(agg) -> str:
    """Our headline beside the paper's (docs/evaluation.md), as Markdown."""
    from evaluation.report.benefit import bin_benefit, cfd_change

    lines = [
        "**Against the paper** (paper: RANS CFD at 128^3; ours: this dataset)",
        "",
        "| quantity | paper | ours |",
        "|---|---|---|",
    ]
    per_angle = []
    for ai in range(agg.bins.shape[1]):
        m = agg.bin_mask(None, ai)
        if m.any():
            per_angle.append((agg.bins.angle_label(ai), -cfd_change(agg, "energy_j", m)))
    lines.append(
        "| cfd vs current energy saving per angle bin | "
        + paper.CFD_ENERGY_SAVING
        + " | "
        + ", ".join(f"{a}: {v:.1f} %" for a, v in per_angle)
        + " |"
    )
    cells = list(agg.cells())

    def per_bin(metric):
        return [cfd_change(agg, metric, m) for _, _, m in cells]

    hv, ln, tu = per_bin("high_velocity_cells"), per_bin("length_m"), per_bin("turbulent_cells")
    finite = lambda xs: [x for x in xs if np.isfinite(x)] or [float("nan")]  # noqa: E731
    lines.append(
        f"| high-velocity cells, cfd vs current | {paper.CFD_HIGH_VELOCITY} | "
        f"{min(finite(hv)):+.1f} % to {max(finite(hv)):+.1f} % over bins |"
    )
    lines.append(
        f"| path length, cfd vs current | {paper.CFD_LENGTH} | {min(finite(ln)):+.1f} % to {max(finite(ln)):+.1f} % |"
    )
    lines.append(
        f"| turbulent cells, cfd vs current | {paper.CFD_TURBULENT} | "
        f"{min(finite(tu)):+.1f} % to {max(finite(tu)):+.1f} % |"
    )
    for s in agg.surrogates():
        if agg.can_collide(s):
            lines.append(path_approximator_line(agg, s))
    hi = agg.bin_mask(agg.bins.shape[0] - 1, agg.bins.shape[1] - 1)
    for s in agg.surrogates():
        if agg.can_collide(s):
            continue
        if not hi.any():
            break
        e = bin_benefit(agg, s, "energy_j", hi)
        h = bin_benefit(agg, s, "high_velocity_cells", hi)
        fmt = lambda b: f"{100 * b.value:.1f} %" if b.defined else f"undefined ({b.reason})"  # noqa: E731
        lines.append(
            f"| benefit recovered by {s} at {agg.bins.speed_label(agg.bins.shape[0] - 1)}, "
            f"{agg.bins.angle_label(agg.bins.shape[1] - 1)} | "
            f"{paper.SURROGATE_BENEFIT_HARDEST_BIN} | energy {fmt(e)}, high-velocity {fmt(h)} "
            "|"
        )
    return "\n".join(lines) + "\n"


def path_approximator_line(agg, row: str) -> str:
    """A path approximator's energy against ``current`` per angle bin, beside the paper's."""
    from evaluation.report.benefit import BenefitArrays, change_against_current

    cells = []
    for ai in range(agg.bins.shape[1]):
        m = agg.bin_mask(None, ai)
        if m.any():
            v = change_against_current(BenefitArrays.of(agg, row, "energy_j", m))
            cells.append(f"{agg.bins.angle_label(ai)}: {100 * v:+.1f} %")
    collided = 100 * float((~agg.valid(row, agg.bin_mask(None, None))).mean())
    theirs = paper.PATH_NN_ENERGY_VS_CURRENT.get(row, "n/a")
    return (
        f"| {row} energy vs current (collision-free trajectories) | {theirs} | "
        + ", ".join(cells)
        + f"; {collided:.0f} % of trajectories collide |"
    )


def inference_text(inference: dict) -> str:
    """The settings that change the field of the checkpoint rows, in one sentence ('' when none);
    row by row when the rows ran with different ones (their own inference.json)."""
    rows = inference.get("rows") or {}
    if rows:
        parts = [
            f"{name}: "
            + (", ".join(_said(r, inference)) or "as it predicts alone")
            + f" ({r.get('settings_from', 'config')})"
            for name, r in rows.items()
        ]
        return f" Checkpoint rows: {'; '.join(parts)}."
    said = _said(inference, inference)
    source = inference.get("settings_from")
    return (
        (f" Checkpoint rows: {'; '.join(said)}" + (f" (from {source})" if source and source != "config" else "") + ".")
        if said
        else ""
    )


def _said(settings: dict, inference: dict) -> list[str]:
    """What a row's settings did to its field: their own words (InferenceSettings.changes), then
    each mirror plane with the conditions it held at."""
    return list(settings.get("changes") or ()) + [
        _mirror_text(name, inference) for name in settings.get("symmetry") or ()
    ]


def _mirror_text(name: str, inference: dict) -> str:
    """Which scored fields a mirror plane changed: it holds at some headings only (y: 0 deg)."""
    applied = (inference.get("symmetry_applied") or {}).get(name)
    where = (
        ""
        if applied is None
        else (
            f" at the {applied} scored conditions whose heading it holds at"
            if applied
            else " at none of the scored conditions (it holds at heading 0 only): no field was changed by it"
        )
    )
    return f"each field averaged with its mirror image about the {name} plane (eval.symmetry){where}"
