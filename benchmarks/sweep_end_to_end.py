"""Wall time of a whole checkpoint sweep, end to end, as a user runs it:

    python benchmarks/sweep.py --end-to-end [--checkpoints 19] [--resolution 128] [--n-jobs 2]

Makes ``--checkpoints`` copies of the shipped PatchGAN whose weights are scaled by 1 + 1e-3 x
N(0, 1) (distinct files, so every (checkpoint, condition) job is computed, with fields close to a
trained model's, so each job costs what a real sweep's does), then runs ``python evaluate.py``
on them over the held-out conditions of the default synthetic set at ``--resolution``, with an
empty cache: reconstruction scores on, the 36-start exact search, the shared baselines of every
condition (``current`` with its 5 random tie-breaks, ``cfd``), no comparison conditions. Prints the
evaluation's wall time (the cache filling, from ``run.json``) and the whole command's, each also
per 1000 (checkpoint, condition) jobs; the per-1000 figures include the shared baselines, so
they overstate the cost of one more checkpoint slightly. The copies are a timing device, not a
study: their scores are not reported.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def perturbed_copies(src: Path, out: Path, n: int) -> list[Path]:
    import torch

    from surrogates.checkpoints.loading import read_checkpoint

    raw = read_checkpoint(src)
    paths = []
    for k in range(n):
        g = torch.Generator().manual_seed(k)
        ck = dict(raw)
        ck["state_dict"] = {
            name: t * (1 + 1e-3 * torch.randn(t.shape, generator=g)) if t.is_floating_point() else t
            for name, t in raw["state_dict"].items()
        }
        p = out / f"copy{k:02d}.ckpt"
        torch.save(ck, p)
        paths.append(p)
    return paths


def main(argv=None) -> int:
    from surrogates.hardware import hardware_name

    ap = argparse.ArgumentParser(prog="benchmarks/sweep.py --end-to-end")
    ap.add_argument("--checkpoint", default=str(ROOT / "checkpoints" / "patchgan" / "model.ckpt"))
    ap.add_argument("--checkpoints", type=int, default=19)
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--n-jobs", type=int, default=2)
    a = ap.parse_args(argv)
    print(f"hardware: {hardware_name()}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "ckpt").mkdir()
        copies = perturbed_copies(Path(a.checkpoint), tmp / "ckpt", a.checkpoints)
        run_dir = tmp / "run"
        cmd = [
            sys.executable,
            str(ROOT / "evaluate.py"),
            f"dataset={ROOT / 'data' / f'synthetic_{a.resolution}.h5'}",
            f"resolution={a.resolution}",
            f"ckpt=[{','.join(str(p) for p in copies)}]",
            f"eval.run_dir={run_dir}",
            f"eval.n_jobs={a.n_jobs}",
            "eval.progress=false",
            "eval.compare_train=false",
            "eval.paper_heuristic=false",
            "path_nn.current_nn=null",
            "path_nn.cfd_nn=null",
            f"hydra.run.dir={tmp / 'hydra'}",
        ]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        whole = time.perf_counter() - t0
        run = json.loads(next((run_dir / "report").glob("*/run.json")).read_text())
    bench = run["benchmark"]
    n_pairs = a.checkpoints * bench["conditions"]
    print(
        f"{a.checkpoints} checkpoints x {bench['conditions']} held-out conditions = "
        f"{n_pairs} (checkpoint, condition) jobs "
        f"+ {bench['conditions']} shared-baseline jobs at {a.resolution}^3, eval.n_jobs={a.n_jobs}, empty cache"
    )
    print(
        f"evaluation (cache filling): {bench['seconds']:.0f} s = "
        f"{bench['seconds'] / 60:.2f} min; per 1000 jobs "
        f"{bench['seconds'] * 1000 / n_pairs / 60:.2f} min"
    )
    print(
        f"whole evaluate.py command (start-up, report included): {whole:.0f} s; per 1000 "
        f"jobs {whole * 1000 / n_pairs / 60:.2f} min"
    )
    return 0
