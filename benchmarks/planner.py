"""Planner benchmark at 128^3 on a synthetic wake: python benchmarks/planner.py [--resolution R]

Prints: exact all-starts search time (auto queue, and the 8-ary heap; the bucket queue's A* on
the x-plane bound against the same kernel without it, ``planning.exact.PLANE_BOUND_WEIGHT`` = 0,
which settles the nodes the plain Dijkstra did but is not the kernel of before: that one, at
4096bea, loaded beside today's in one process, took 1.07x the bounded search's time, median of 21
interleaved paired calls, 128^3 truth, 2-core AMD EPYC); scipy.sparse.csgraph.dijkstra solve time on the same graph
(graph build timed apart) and the ratio; numba compile time cold and from cache (fresh
subprocesses); the paper's mean-drag A* per start, its suboptimal starts and gap; admissible A*.
All times are wall seconds on this machine, measured in one process, median of --repeat runs.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.sparse.csgraph import dijkstra

from planning import DragModel, exact, plan, sample_starts
from surrogates.cli import whole
from evaluation.score.workers import retain_freed_memory
from planning.reference import csgraph
from surrogates.data.sampling import synthesize


COMPILE_SNIPPET = """
import time, numpy as np
t = time.perf_counter()
from planning import plan
v = np.ones((8, 8, 8)); s = np.zeros((8, 8, 8), bool)
plan(v, s, (0, 0, 0), [(7, 7, 7)], 1.0)
plan(v, s, (0, 0, 0), [(7, 7, 7)], 1.0, method="astar")
print(time.perf_counter() - t)
"""


def compile_times() -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        run = lambda: float(
            subprocess.run(
                [sys.executable, "-c", COMPILE_SNIPPET], env=env, check=True, capture_output=True, text=True
            ).stdout.split()[-1]
        )  # noqa: E731
        return run(), run()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", type=whole(8, 512), default=128)
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--angle", type=float, default=30.0)
    ap.add_argument("--repeat", type=whole(1, 1000), default=5)
    ap.add_argument("--astar-starts", type=whole(1, 10000), default=36)
    a = ap.parse_args()
    drag = DragModel()
    f = synthesize(a.speed, a.angle, a.resolution)
    starts = sample_starts(f.solid, 36, seed=0)
    R = a.resolution
    print(
        f"field: synthetic wake U={a.speed} m/s theta={a.angle} deg, {R}^3, "
        f"{int((~f.solid).sum())} traversable voxels, 36 starts on x={R - 1}"
    )

    cold, cached = compile_times()
    print(f"numba compile + first call: cold {cold:.2f} s, cached {cached:.2f} s (fresh processes, 8^3 call)")

    plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m)  # warm
    plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m, queue="heap")
    exact_t, heap_t, scipy_t = [], [], []
    t0 = time.perf_counter()
    G = csgraph(f.velocity.astype(np.float64), f.solid, f.voxel_m, drag, reverse=True)
    build = time.perf_counter() - t0
    g = int(np.ravel_multi_index(f.goal_index, f.velocity.shape))
    fresh_t, plain_t = [], []
    weight = exact.PLANE_BOUND_WEIGHT
    for _ in range(a.repeat):  # interleaved so both see the same machine state
        retain_freed_memory(False)  # glibc's default: every large work array faulted in afresh
        fresh_t.append(plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m).search_seconds)
        retain_freed_memory(True)  # as evaluate.py's workers run
        r = plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m)
        exact_t.append(r.search_seconds)
        exact.PLANE_BOUND_WEIGHT = 0.0  # the plain search (before)
        rp = plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m)
        exact.PLANE_BOUND_WEIGHT = weight
        plain_t.append(rp.search_seconds)
        rh = plan(f.velocity, f.solid, f.goal_index, starts, f.voxel_m, queue="heap")
        heap_t.append(rh.search_seconds)
        t0 = time.perf_counter()
        d = dijkstra(G, indices=g)
        scipy_t.append(time.perf_counter() - t0)
    ref = d[np.ravel_multi_index(starts.T, f.velocity.shape)]
    err = float(np.max(np.abs(ref - r.costs) / ref))
    te, ts, th = float(np.median(exact_t)), float(np.median(scipy_t)), float(np.median(heap_t))
    assert np.array_equal(rh.costs, r.costs), "heap and bucket queues disagree"
    assert np.allclose(rp.costs, r.costs, rtol=1e-12, atol=0) and all(
        np.array_equal(p, q) for p, q in zip(rp.paths, r.paths)
    ), "the plane bound changed a result"
    print(
        f"exact (reverse Dijkstra, all 36 starts, queue={r.queue}): {te:.3f} s median of "
        f"{a.repeat} (min {min(exact_t):.3f}), {r.expanded} nodes settled"
    )
    tp = float(np.median(plain_t))
    print(
        "exact without the x-plane bound (PLANE_BOUND_WEIGHT=0, plain Dijkstra order): "
        f"{tp:.3f} s median (min {min(plain_t):.3f}), {rp.expanded} nodes settled; bound "
        f"/ plain = {te / tp:.2f} (same costs and paths)"
    )
    print(
        "exact, freed memory returned to the kernel (glibc default thresholds): "
        f"{float(np.median(fresh_t)):.3f} s median; retained / returned = "
        f"{te / float(np.median(fresh_t)):.2f}"
    )
    print(f"exact with the 8-ary indexed heap: {th:.3f} s median; heap/{r.queue} = {th / te:.2f}x; same costs")
    print(
        f"scipy csgraph dijkstra, same graph: solve {ts:.3f} s median (build {build:.2f} "
        f"s apart); ratio scipy/exact = {ts / te:.2f}x; max rel cost diff {err:.1e}"
    )

    k = min(a.astar_starts, 36)
    pm = plan(f.velocity, f.solid, f.goal_index, starts[:k], f.voxel_m, method="astar", heuristic="paper_mean")
    gap = pm.costs / r.costs[:k] - 1.0
    sub = int((gap > 1e-9).sum())
    print(
        f"paper mean-drag A*: {pm.search_seconds / k * 1e3:.1f} ms per start ({pm.expanded / k:.0f} expanded/start); "
        f"suboptimal {sub}/{k} starts; gap mean {100 * gap.mean():.3f} % max {100 * gap.max():.3f} %"
    )
    ad = plan(f.velocity, f.solid, f.goal_index, starts[:k], f.voxel_m, method="astar", heuristic="admissible")
    print(
        f"admissible A* (min drag x distance): {ad.search_seconds / k:.3f} s per start; "
        f"max rel diff to exact {float(np.max(np.abs(ad.costs / r.costs[:k] - 1))):.1e}"
    )


if __name__ == "__main__":
    main()
