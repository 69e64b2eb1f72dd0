"""What a GPU gives: per-model training step time and peak memory, and one 128^3 evaluation job.

    python benchmarks/training.py --gpu-check [--resolutions 64,128] [--batch 4] [--steps 5]

Needs a CUDA device (exits 2 without one). For each 3D model (and the slice model) at each grid:
``--steps`` training batches in bf16-mixed after one warm-up, synchronised, with
``torch.cuda.max_memory_allocated``; a configuration that runs out of memory is reported as such.
Then the per-(checkpoint, condition) evaluation job of the shipped PatchGAN on the 128^3 grid with
the prediction on the GPU (``eval.device=cuda``) and the search on the CPU. Prints the card's name
beside every figure.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def train_step_figures(model: str, R: int, batch: int, steps: int) -> str:
    from hydra.utils import instantiate

    from surrogates.config import compose_cfg

    cfg = compose_cfg(overrides=[f"model={model}", f"data.resolution={R}", "trainer=gpu"])
    dev = torch.device("cuda")
    m = instantiate(cfg.model).to(dev)  # the module's maths outside a Trainer: one G and one D step
    opt_g, opt_d = m.configure_optimizers()
    vol = 1 + 0.01 * torch.randn(batch, 1, R, R, R, device=dev)
    b = {
        "volume": vol,
        "horizontal": vol[:, :, :, :, R // 2],
        "vertical": vol[:, :, :, R // 2, :],
        "speed": torch.full((batch,), 2.5, device=dev),
        "angle": torch.full((batch,), 25.0, device=dev),
    }
    real = m.target(b)

    def step():
        with torch.autocast("cuda", dtype=torch.bfloat16):
            fake = m.generate(b)
            terms = m.generator_terms(fake, real, b)
            loss = sum(m.hparams.loss[k] * v for k, v in terms.items())
        opt_g.zero_grad(set_to_none=True)
        loss.backward()
        opt_g.step()
        real_in = real.detach().requires_grad_(True)
        from torch.nn.attention import SDPBackend, sdpa_kernel

        from surrogates.models import losses as Lf

        with torch.autocast("cuda", dtype=torch.bfloat16):
            with sdpa_kernel(SDPBackend.MATH):
                rl = m.discriminator(real_in, b["speed"], b["angle"])
            fl = m.discriminator(fake.detach(), b["speed"], b["angle"])
            ld = Lf.hinge_d(rl, fl) + 0.5 * m.hparams.r1_gamma * Lf.r1_penalty(real_in, rl)
        opt_d.zero_grad(set_to_none=True)
        ld.backward()
        opt_d.step()

    try:
        step()
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        torch.cuda.synchronize()
        dt = (time.perf_counter() - t0) / steps
        return f"{dt:.3f} s/batch (G + D with R1), peak {torch.cuda.max_memory_allocated() / 2**30:.1f} GiB"
    except torch.cuda.OutOfMemoryError:
        return "out of memory"
    finally:
        torch.cuda.empty_cache()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks/training.py --gpu-check",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--resolutions", default="64,128")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--steps", type=int, default=5)
    a = ap.parse_args(argv)
    if not torch.cuda.is_available():
        print(
            "--gpu-check: no CUDA device visible (torch.cuda.is_available() is False); nothing measured",
            file=sys.stderr,
        )
        return 2
    name = torch.cuda.get_device_name(0)
    print(f"device: {name}, torch {torch.__version__}, CUDA {torch.version.cuda}")
    for R in (int(r) for r in a.resolutions.split(",")):
        for model in ("patchgan", "gan2d3d_sa"):
            print(f"{name} | {model} | {R}^3 | batch {a.batch} | {train_step_figures(model, R, a.batch, a.steps)}")
    from evaluation.score.benchmark import BenchmarkSettings, run_condition
    from surrogates.inference.settings import InferenceSettings
    from evaluation.score.sources import CheckpointSource
    from surrogates.data.build import ensure_synthetic

    data = ROOT / "data" / "synthetic_128.h5"
    ensure_synthetic(data, 128)
    settings = BenchmarkSettings(dataset=str(data), paper_heuristic=False)
    src = CheckpointSource(
        "gpu",
        str(ROOT / "checkpoints/slice2d/model.ckpt"),
        str(ROOT / "checkpoints/patchgan/model.ckpt"),
        InferenceSettings(device="cuda"),
    )
    with tempfile.TemporaryDirectory() as tmp:
        run_condition(settings, [src], tmp, 7, True, only=["gpu"])  # warm-up
        times = []
        for i in (260, 512):
            t0 = time.perf_counter()
            run_condition(settings, [src], tmp, i, True, only=["gpu"])
            times.append(time.perf_counter() - t0)
    print(
        f"{name} | evaluation job at 128^3 (prediction on the GPU, search on the CPU) | "
        f"{sum(times) / len(times):.2f} s per (checkpoint, condition)"
    )
    return 0
