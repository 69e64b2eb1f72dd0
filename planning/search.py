"""Energy-optimal 3D path planning on a 26-connected voxel grid (docs/evaluation.md).

>>> import numpy as np
>>> v = np.ones((8, 8, 8)); solid = np.zeros((8, 8, 8), bool)
>>> r = plan(v, solid, goal=(0, 0, 0), starts=[(7, 0, 0)], voxel_m=1.0)
>>> r.paths[0][0].tolist(), r.paths[0][-1].tolist(), len(r.paths[0])
([7, 0, 0], [0, 0, 0], 8)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from . import kernels
from .drag import DragModel
from .errors import PlanningError
from .exact import extract_paths, reverse_search, uniform_value, unit_search

METHODS = ("exact", "astar")
HEURISTICS = ("admissible", "paper_mean")
QUEUES = ("auto", "heap", "buckets")
TIE_BREAKS = ("geometric", "random", "parent")


@dataclass
class PlanResult:
    """Planner output for K starts of one field.

    paths: K arrays (L_k, 3) int voxel indices, start first, goal last; costs: (K,) J on the
    field planned on; search_seconds: wall time of the search alone (s); expanded: nodes taken
    off the open set (summed over starts for A*); method, heuristic, queue: what ran;
    tie_break_paths: one list of K random optimal paths per seed of ``tie_break_seeds`` (from
    the same search; empty unless asked for).
    """

    paths: list[np.ndarray]
    costs: np.ndarray
    search_seconds: float
    expanded: int
    method: str
    heuristic: str | None = None
    queue: str = "heap"
    per_start_seconds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tie_break_paths: list[list[np.ndarray]] = field(default_factory=list)


class PaddedGrid:
    """Flat, one-voxel-padded view of an (R0, R1, R2) grid for the numba kernels."""

    def __init__(self, shape: tuple[int, int, int]):
        self.shape = tuple(int(s) for s in shape)
        self.padded = tuple(s + 2 for s in self.shape)
        P0, P1, P2 = self.padded
        self.strides = np.array([P1 * P2, P2, 1], np.int64)
        d = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)])
        self.offsets = (d @ self.strides).astype(np.int64)
        self.unit_lengths = np.sqrt((d * d).sum(1)).astype(np.float64)

    def pad(self, arr: np.ndarray, fill) -> np.ndarray:
        out = np.full(self.padded, fill, dtype=arr.dtype)
        out[1:-1, 1:-1, 1:-1] = arr
        return out.ravel()

    def flat(self, idx: np.ndarray) -> np.ndarray:
        idx = np.atleast_2d(np.asarray(idx, np.int64))
        return (idx + 1) @ self.strides

    def unflat(self, flat: np.ndarray) -> np.ndarray:
        flat = np.asarray(flat, np.int64)
        i = flat // self.strides[0]
        j = (flat % self.strides[0]) // self.strides[1]
        k = flat % self.strides[1]
        return np.stack([i, j, k], axis=-1) - 1


def _check_inputs(velocity, solid, goal, starts, voxel_m):
    v = np.asarray(velocity)
    s = np.asarray(solid)
    if v.ndim != 3:
        raise PlanningError(f"velocity: expected a 3D array (R, R, R) m/s, got shape {v.shape}")
    if s.shape != v.shape:
        raise PlanningError(f"solid: expected shape {v.shape} (as velocity), got {s.shape}")
    if s.dtype != np.bool_:
        raise PlanningError(f"solid: expected dtype bool, got {s.dtype}")
    if not (np.isfinite(voxel_m) and voxel_m > 0):
        raise PlanningError(f"voxel_m: expected a positive length in metres, got {voxel_m!r}")
    free = ~s
    vf = v[free]
    if not np.isfinite(vf).all():
        raise PlanningError(
            f"velocity: expected finite values on traversable voxels, found {int((~np.isfinite(vf)).sum())} NaN/inf"
        )
    if (vf < 0).any():
        raise PlanningError(f"velocity: expected magnitudes >= 0 m/s, found minimum {float(vf.min())}")
    goal = tuple(int(g) for g in goal)
    _check_voxel("goal", goal, s)
    st = np.asarray(starts, dtype=np.int64).reshape(-1, 3)
    if len(st) == 0:
        raise PlanningError("starts: expected at least one start voxel")
    for n, p in enumerate(st):
        _check_voxel(f"starts[{n}]", tuple(int(c) for c in p), s)
    return v, s, goal, st


def _check_voxel(name, p, solid):
    if len(p) != 3 or any(not 0 <= c < n for c, n in zip(p, solid.shape)):
        raise PlanningError(f"{name}: {p} is outside the grid {solid.shape}")
    if solid[p]:
        raise PlanningError(f"{name}: {p} is a solid (hull) voxel; expected a traversable one")


def plan(
    velocity: np.ndarray,
    solid: np.ndarray,
    goal: Sequence[int],
    starts: Sequence[Sequence[int]] | np.ndarray,
    voxel_m: float,
    *,
    drag: DragModel = DragModel(),
    method: str = "exact",
    heuristic: str = "admissible",
    queue: str = "auto",
    tie_break: str = "geometric",
    tie_seed: int = 0,
    tie_break_seeds: Sequence[int] = (),
    reuse_uniform: bool = True,
) -> PlanResult:
    """Minimum-energy paths from each start to ``goal``.

    velocity: (R0, R1, R2) m/s, the field planned on; solid: same shape, bool, non-traversable; goal: voxel
    index; starts: (K, 3) voxel indices; voxel_m: voxel edge (m). ``method="exact"`` solves every start with
    one Dijkstra search from the goal over reversed edges, on a bucket queue when the drag range allows and an
    indexed 8-ary heap otherwise (:func:`planning.exact.choose_queue`); both are exact. ``queue="heap"`` or
    ``"buckets"`` forces one. ``method="astar"`` runs one A* per start, with ``heuristic="admissible"``
    (minimum drag over traversable voxels x Euclidean distance: exact) or ``"paper_mean"`` (the paper's mean
    drag x distance, which can overestimate and return non-optimal paths).

    Equal-cost paths (common: in a uniform field many lattice paths tie exactly) are told apart
    by ``tie_break`` (exact method): ``"geometric"`` (default) takes the optimal path that stays
    closest to the straight start-goal segment (least summed squared distance of its voxels
    from it), ``"random"`` a random optimal path (seeded by ``tie_seed``), ``"parent"`` whatever
    the search's queue order left. Only the field planned on and the geometry decide.
    ``tie_break_seeds`` (exact method) also returns, from the same search, one set of random
    optimal paths per seed (what :func:`tie_break_spread` gives, without searching again).

    A field with one velocity on every traversable voxel (the ``current`` planner's) is solved
    from one unit-velocity search per (solid, goal, voxel_m, drag), kept for the process
    (``reuse_uniform=False`` searches afresh): the same paths, costs equal to rounding (tested);
    ``search_seconds`` is then the extraction's alone.
    """
    if method not in METHODS:
        raise PlanningError(f"method: expected one of {METHODS}, got {method!r}")
    if queue not in QUEUES:
        raise PlanningError(f"queue: expected one of {QUEUES}, got {queue!r}")
    if tie_break not in TIE_BREAKS:
        raise PlanningError(f"tie_break: expected one of {TIE_BREAKS}, got {tie_break!r}")
    if method == "astar" and heuristic not in HEURISTICS:
        raise PlanningError(f"heuristic: expected one of {HEURISTICS}, got {heuristic!r}")
    v, s, goal, st, grid, force, blocked, lengths, g, targets, max_len = _prepare(
        velocity, solid, goal, starts, voxel_m, drag
    )

    if method == "exact":
        t0 = time.perf_counter()
        stats = kernels.free_force_stats(force, blocked, int(grid.strides[0])) if queue != "heap" else None
        # a uniform field has one drag: only then is the velocity itself compared
        uniform = uniform_value(v, s) if reuse_uniform and queue != "heap" and stats[0] == stats[1] else None
        if uniform is not None:
            # the cost-to-go of a uniform field is the drag times that of the unit field, and
            # its optimal paths are the unit field's: one search per geometry serves them all
            force, dist, parent, expanded, used = unit_search(grid, s, goal, float(voxel_m), drag)
            costs = dist[targets] * (float(drag.force(np.float64(uniform))) / float(force[g]))
        else:
            # the tie-breaks read their paths off dist; the search's own tree is needed for
            # tie_break="parent" and, rarely, where zero-drag voxels break a tight DAG: then
            # the same search runs again and keeps it
            dist, parent, expanded, used = reverse_search(
                grid,
                v,
                s,
                drag,
                force,
                blocked,
                lengths,
                g,
                targets,
                queue,
                stats=stats,
                want_parent=tie_break == "parent",
            )
            if parent.size == 0:
                parent = lambda: reverse_search(
                    grid, v, s, drag, force, blocked, lengths, g, targets, queue, stats=stats
                )[1]  # noqa: E731
            costs = dist[targets]
        _check_reachable(costs, st)
        t1 = time.perf_counter()
        paths, spread = extract_paths(
            grid, dist, parent, force, blocked, lengths, targets, g, tie_break, tie_seed, tie_break_seeds, max_len
        )
        # the spread's paths come from the same DAGs; its share of the time is not the search's
        secs = t1 - t0 + (time.perf_counter() - t1) / (1 + len(tie_break_seeds))
        return PlanResult(paths, costs, secs, int(expanded), "exact", None, queue=used, tie_break_paths=spread)

    free_force = drag.force(v[~s])
    h_per_m = float(free_force.min() if heuristic == "admissible" else free_force.mean())
    P = force.shape[0]
    coords = grid.unflat(np.arange(P)).astype(np.int32)
    goal_xyz = np.asarray(goal, np.int32)
    dist = np.full(P, np.inf)
    parent = np.full(P, -1, np.int32)
    pos = np.full(P, -1, np.int32)
    hnode = np.empty(P, np.int32)
    hkey = np.empty(P, np.float64)
    touched = np.empty(P, np.int64)
    costs = np.empty(len(targets))
    per = np.empty(len(targets))
    paths, expanded = [], 0
    for n, t in enumerate(targets):
        t0 = time.perf_counter()
        c, e, nt = kernels.astar(
            force,
            blocked,
            grid.offsets,
            lengths,
            int(t),
            g,
            coords,
            goal_xyz,
            h_per_m,
            float(voxel_m),
            dist,
            parent,
            pos,
            hnode,
            hkey,
            touched,
        )
        per[n] = time.perf_counter() - t0
        costs[n] = c
        expanded += int(e)
        if np.isfinite(c):
            paths.append(grid.unflat(kernels.follow(parent, g, int(t), max_len))[::-1])
        kernels.reset_touched(touched, nt, dist, parent, pos)
    _check_reachable(costs, st)
    return PlanResult(paths, costs, float(per.sum()), expanded, "astar", heuristic, queue="heap", per_start_seconds=per)


def _prepare(velocity, solid, goal, starts, voxel_m, drag):
    """Checked inputs and the padded flat arrays every search runs on."""
    v, s, goal, st = _check_inputs(velocity, solid, goal, starts, voxel_m)
    grid = PaddedGrid(v.shape)
    force = grid.pad(drag.force(np.where(s, 0.0, v)), 0.0)
    blocked = grid.pad(s.astype(np.uint8), np.uint8(1))
    lengths = grid.unit_lengths * float(voxel_m)
    g = int(grid.flat(goal)[0])
    targets = grid.flat(st)
    return v, s, goal, st, grid, force, blocked, lengths, g, targets, int(np.prod(v.shape)) + 1


def tie_break_spread(
    velocity: np.ndarray,
    solid: np.ndarray,
    goal: Sequence[int],
    starts: Sequence[Sequence[int]] | np.ndarray,
    voxel_m: float,
    seeds: Sequence[int],
    *,
    drag: DragModel = DragModel(),
) -> list[list[np.ndarray]]:
    """Random optimal paths for every start, one set per seed in ``seeds``, from one exact
    search: the spread of a planner whose field leaves many paths tied (``current``).

    Returns ``[paths for seed in seeds]``; each is a list of K (L, 3) voxel paths, all of the
    optimal cost on ``velocity``.
    """
    return plan(velocity, solid, goal, starts, voxel_m, drag=drag, tie_break_seeds=seeds).tie_break_paths


def _check_reachable(costs, starts):
    bad = np.flatnonzero(~np.isfinite(costs))
    if bad.size:
        which = ", ".join(f"starts[{i}]={tuple(int(c) for c in starts[i])}" for i in bad[:5])
        raise PlanningError(f"{bad.size} start(s) cannot reach the goal: {which}")


def path_cost(path: np.ndarray, velocity: np.ndarray, voxel_m: float, drag: DragModel = DragModel()) -> float:
    """Energy (J) of ``path`` (L, 3) on ``velocity``: sum of F_D(n_{i+1}) x step length
    (the one energy function of every path: :func:`planning.metrics.energy_cost`)."""
    from .metrics import energy_cost

    return energy_cost(path, velocity, voxel_m, drag)
