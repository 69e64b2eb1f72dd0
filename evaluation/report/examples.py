"""Example figures of a report: trajectories of every row at chosen conditions, and ParaView files."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from evaluation.score.records import decode_paths
from evaluation.score.sources import FIELD, PAPER_ASTAR

log = logging.getLogger(__name__)


def nearest_condition(ds, speed, angle, among=None) -> int:
    """The condition nearest (speed, angle), among the indices ``among`` when given."""
    idx = np.arange(len(ds.speed)) if among is None or not len(among) else np.asarray(among, int)
    return int(idx[np.argmin((ds.speed[idx] - speed) ** 2 / 25 + (ds.angle[idx] - angle) ** 2 / 2500)])


def example_trajectories(ds, records, sources, examples, figs: Path, among=None, n_shown: int = 6) -> None:
    """Figures (and ParaView files) of the first ``n_shown`` starts of every row at each example
    (speed, angle): the paths come from the records, only the surrogates' fields are predicted
    again (for the .vti files); the paper's A* is left out (it is the cfd field's other search)."""
    from evaluation.report import figures as plots
    from planning import current_field

    by: dict[int, list] = {}
    for r in records:
        by.setdefault(r.index, []).append(r)
    field_sources = [s for s in sources if s.kind == FIELD]
    for sp, an in examples:
        i = nearest_condition(ds, sp, an, among)
        truth = ds.velocity[i]
        speed, angle = float(ds.speed[i]), float(ds.angle[i])
        paths = {r.planner: decode_paths(r.paths)[:n_shown] for r in by.get(i, []) if r.planner != PAPER_ASTAR}
        fields = {"current": current_field(truth, ds.solid), "cfd": truth}
        fields.update({s.name: s.predict(speed, angle, ds.resolution, truth, ds.solid)[0] for s in field_sources})
        plots.trajectory_figure(
            truth,
            ds.solid,
            paths,
            f"U = {speed:.1f} m/s, theta = {angle:.0f} deg, {n_shown} of the {by[i][0].n_starts} starts",
            figs / f"trajectories_U{speed:.1f}_theta{angle:.0f}.png",
        )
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
                write_field_vti(
                    folder / f"field_{stem}_{name}.vti", truth, ds.solid, ds.voxel_m, ds.origin_m, prediction=f
                )
    except ImportError as exc:
        log.warning("no vtk/ folder: %s", exc)
