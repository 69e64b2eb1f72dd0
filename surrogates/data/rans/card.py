"""The data card of a RANS dataset file: how it was made, from the file's own metadata."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _how_converged(conds: list[dict]) -> str:
    """``121 by residuals, 30 by forces, 3 time-averaged (...)``: how the conditions converged."""
    # a record from before the force criterion (None) converged by its residuals
    names = {None: "by residuals", "residuals": "by residuals", "forces": "by forces", "time-average": "time-averaged"}
    counts: dict[str, int] = {}
    for c in conds:
        k = names.get(c.get("convergence"), str(c.get("convergence")))
        counts[k] = counts.get(k, 0) + 1
    text = ", ".join(f"{n} {k}" for k, n in counts.items())
    avg = [c for c in conds if c.get("convergence") == "time-average"]
    if avg:
        text += (
            " over "
            + ", ".join(f"{c.get('averaged_iterations')}" for c in avg)
            + " iterations after the cap or the forces' settling, the mean drag of the window's halves within "
            + f"{100 * max(c.get('mean_force_variation') or 0 for c in avg):.2g} %"
        )
    return text


def data_card(
    path: str | Path,
    rebuild_command: str,
    split: dict | None = None,
    how_run: str = "two cases at once on a 2-core AMD EPYC, often beside other jobs",
    notes=(),
) -> str:
    """Markdown: source, solver and case settings, mesh sizes, convergence, wall time per
    condition (``how_run``: on what and beside what the cases ran), the conditions, the files it
    was merged from, (``split``) the train/val/test conditions of a training split, and ``notes``
    (lines the caller adds: the grid uncertainty, a validation figure)."""
    from ..dataset import load_dataset

    with load_dataset(path) as ds:
        meta, source, R, n = ds.metadata, ds.source, ds.resolution, ds.n_conditions
        speeds, angles = sorted(set(ds.speed.tolist())), sorted(set(ds.angle.tolist()))
        size = Path(path).stat().st_size / 1e6
    conds = meta.get("conditions", [])
    it = np.array([c["iterations"] for c in conds])
    wall = np.array([c["wall_s"] for c in conds])
    cells = np.array([c["cells"] for c in conds])
    res = {
        k: max(c["residuals"][k] for c in conds)
        for k in ("U", "p", "k", "omega")
        if all(k in c["residuals"] for c in conds)
    }
    restarted = sum(c.get("restart_from_speed") is not None for c in conds)
    case = meta.get("case", {})
    lines = [
        f"# Data card: `{Path(path).name}`",
        "",
        f"* Source: `{source}`; {n} conditions, {len(speeds)} speeds ({', '.join(f'{s:g}' for s in speeds)} m/s) x "
        f"{len(angles)} headings ({', '.join(f'{a:g}' for a in angles)} deg); {R}^3 "
        f"voxels of {155.0 / R:.3f} m; {size:.1f} MB.",
        "* Solver: "
        f"{meta.get('solver') or source.replace('openfoam-', 'OpenFOAM ').replace('-', ' ')}; "
        f"steady, nu = {meta.get('nu_m2_s', 1e-6):g} m^2/s; "
        f"mesh `{case.get('mesh')}` ({cells.min():,}-{cells.max():,} cells, snappyHexMesh on a 32^3 background); "
        f"converged when every initial residual is below {case.get('residual')} (cap "
        f"{case.get('max_iterations')} iterations).",
        f"* Convergence: every condition converged ({_how_converged(conds)}); {it.min()}-{it.max()} iterations "
        f"(median {int(np.median(it))}); "
        f"the largest final initial residuals over all conditions: "
        + ", ".join(f"{k} {v:.4g}" for k, v in res.items())
        + ".",
        f"* Wall time per condition (solve, sampling and case set-up; {how_run}): "
        f"{wall.min():.0f}-{wall.max():.0f} s, median {np.median(wall):.0f} s; {restarted} of {n} started from a "
        "neighbouring speed's scaled fields; each heading's mesh is built once "
        "(blockMesh, snappyHexMesh, checkMesh) and not included.",
        *_propelled_lines(conds),
        f"* Bay: {meta.get('bay', '')}; voxels filled that way: {sum(c.get('filled_voxels') or 0 for c in conds)}.",
        _left_out_line(meta.get("left_out", [])),
        *(
            [
                "* Merged (`python -m surrogates.data merge`) from: "
                + "; ".join(f"`{Path(m['file']).name}` ({m['conditions']} conditions)" for m in meta["merged_from"])
                + "."
            ]
            if meta.get("merged_from")
            else []
        ),
        f"* Rebuild: `{rebuild_command}` (cases under `--cases`; a rerun resumes).",
        "* Velocity magnitude only, float16 (a rebuild without `--no-vectors` stores `velocity_vector` too).",
        *(f"* {n}" for n in notes),
    ]
    if split:
        lines += ["", "## Training split (held-out conditions for every model number)", ""]
        for k in ("train", "val", "test"):
            pairs = split.get(k, [])
            lines.append(f"* {k} ({len(pairs)}): " + ", ".join(f"({s:g}, {a:g})" for s, a in pairs))
    lines += [
        "",
        "Per-condition provenance (JSON, as stored in the file's `metadata` attribute):",
        "",
        "```json",
        json.dumps(conds[:3], indent=None)[:1500] + (" ..." if len(conds) > 3 else ""),
        "```",
        "",
    ]
    return "\n".join(lines)


def _left_out_line(left: list[str]) -> str:
    """The conditions not in the file: each named when few, else counted by reason (a partial
    ``--collect`` file leaves most of the plan out)."""
    if len(left) <= 10:
        return f"* Left out: {', '.join(left) or 'none'}."
    reasons: dict[str, int] = {}
    for line in left:
        why = line.split(": ", 1)[-1]
        reasons[why] = reasons.get(why, 0) + 1
    return f"* Left out: {len(left)} conditions (" + "; ".join(f"{n} {why}" for why, n in reasons.items()) + ")."


def _propelled_lines(conds: list[dict]) -> list[str]:
    """The disk's thrust against the hull's drag, the force-converged share, and y+ on the hull."""
    out = []
    prop = [c for c in conds if c.get("thrust_n") is not None and c.get("drag_n")]
    if prop:
        zero = [c for c in prop if abs(c["angle"]) < 1e-6]
        ratio = np.array([c["thrust_n"] / c["drag_n"] for c in zero]) if zero else np.array([np.nan])
        out.append(
            f"* Propeller: thrust {min(c['thrust_n'] for c in prop):.0f}-{max(c['thrust_n'] for c in prop):.0f} N; "
            f"thrust / drag at 0 deg {np.nanmin(ratio):.3f}-{np.nanmax(ratio):.3f} ({len(zero)} conditions); "
            f"{sum(c.get('swirl') is True for c in prop)} of {len(prop)} with swirl; "
            f"{sum(c.get('convergence') == 'forces' for c in prop)} converged on the forces criterion."
        )
        t = np.array([c["thrust_deduction"] for c in prop if c.get("thrust_deduction") is not None])
        if t.size:
            out.append(f"* Thrust deduction t = 1 - D_unpropelled / T: {t.min():.3f}-{t.max():.3f}.")
        d0 = [c for c in prop if c.get("drag0_n")]
        if d0:
            r0 = np.array([c["thrust_n"] / c["drag0_n"] for c in d0])
            out.append(
                f"* Thrust against the 0-deg drag at each condition's speed: {r0.min():.3f}-{r0.max():.3f} "
                f"({len(d0)} conditions)."
            )
    bay = {c.get("bay_open") for c in conds if "bay_open" in c}
    if bay:
        out.append(
            "* Payload bay: "
            f"{'open' if bay == {True} else 'closed' if bay == {False} else 'mixed'} in the "
            "flow solution."
        )
    yp = [c for c in conds if c.get("yplus_mean") is not None]
    if yp:
        m = np.array([c["yplus_mean"] for c in yp])
        b = np.array([c["yplus_in_band"] for c in yp])
        out.append(
            f"* Wall: area-weighted y+ on the hull {m.min():.0f}-{m.max():.0f} (median {np.median(m):.0f}); "
            f"share of the wetted area at y+ 30-300 {b.min():.0%}-{b.max():.0%} (median {np.median(b):.0%})."
        )
    lay = [c["layers"] for c in conds if isinstance(c.get("layers"), dict)]
    if lay:
        ext = np.array([x["faces_extruded"] for x in lay])
        out.append(
            f"* Prism layers: {ext.min():.1%}-{ext.max():.1%} of the hull faces extruded, "
            f"{min(x['mean_layers'] for x in lay):.2f}-{max(x['mean_layers'] for x in lay):.2f} layers on average."
        )
    return out


def card_path(dataset: str | Path) -> Path:
    """Where a dataset file's card goes: beside it, ``DATA_CARD_<stem>.md`` (``rans_`` dropped:
    ``rans_128.h5`` -> ``DATA_CARD_128.md``)."""
    dataset = Path(dataset)
    return dataset.with_name(f"DATA_CARD_{dataset.stem.removeprefix('rans_')}.md")


def write_card(dataset: str | Path, rebuild_command: str, split: dict | None = None, notes=()) -> Path:
    """The data card of ``dataset`` written beside it (atomically), from the file's own metadata
    (``split``, ``notes``: see :func:`data_card`)."""
    from ...atomic import atomic_write_text

    return atomic_write_text(card_path(dataset), data_card(dataset, rebuild_command, split, notes=notes))
