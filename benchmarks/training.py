"""Training and inference benchmark: python benchmarks/training.py [--steps 20]

Modes: ``--gpu-check`` (per-model step time and peak memory on a CUDA device, and one 128^3
evaluation job: benchmarks/training_gpu.py), ``--r1-memory`` (peak memory of the discriminator's
R1 step: benchmarks/training_r1.py); each takes its own options (``--gpu-check --help``).

At 128^3: ``--resolutions 128 --no-forward --steps 3 --memory-budget-gb 16 --checkpointing both``
runs each configuration in its own process within 16 GB, prints its batches/min and peak RSS,
and skips (with the allocator's message) one that would not fit.

Prints batches/min at 32^3 and 64^3 (``--resolutions``), batch 4, fp32 and bf16-mixed, for each 3D model (real
Lightning fit loop: G step, D step, lazy R1 every 4 batches, clipping), and forward time and peak memory at
128^3 for both 3D generators (fresh subprocess each, so peak RSS belongs to that forward alone). Times are
wall seconds on this machine (CPU unless --gpu).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate
from torch.utils.data import DataLoader

from surrogates.config import compose_cfg
from surrogates.data.slices import axis_slices
from surrogates.data.sampling import synthesize_many


class BatchTimer(L.Callback):
    def __init__(self, warmup: int):
        self.warmup, self.times, self._t = warmup, [], 0.0

    def on_train_batch_start(self, *a):
        self._t = time.perf_counter()

    def on_train_batch_end(self, *a):
        self.times.append(time.perf_counter() - self._t)


def batches(R: int, B: int, n: int) -> list[dict]:
    speeds = np.linspace(0.5, 4.5, B * 2)
    angles = np.tile([0.0, 20.0, 40.0, 50.0], B)[: B * 2]
    vols = {i: torch.from_numpy(f.velocity / f.speed) for i, f in synthesize_many(speeds, angles, R)}
    vol = torch.stack([vols[i] for i in range(B * 2)])[:, None]
    h, v = axis_slices(vol)
    out = []
    for k in range(n):
        sel = slice((k % 2) * B, (k % 2) * B + B)
        out.append(
            {
                "volume": vol[sel],
                "horizontal": h[sel].contiguous(),
                "vertical": v[sel].contiguous(),
                "speed": torch.tensor(speeds[sel], dtype=torch.float32),
                "angle": torch.tensor(angles[sel], dtype=torch.float32),
            }
        )
    return out


class ChannelsLast(L.Callback):
    """Weights and input volumes in channels-last-3d memory order (NDHWC)."""

    def on_fit_start(self, trainer, pl_module):
        # Module.to(memory_format=...) refuses models with non-5D parameters: convert the 3D kernels
        with torch.no_grad():
            for p in pl_module.parameters():
                if p.dim() == 5:
                    p.data = p.data.contiguous(memory_format=torch.channels_last_3d)

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        batch["volume"] = batch["volume"].contiguous(memory_format=torch.channels_last_3d)


def steps_per_minute(
    model_name: str,
    R: int,
    B: int,
    precision: str,
    steps: int,
    warmup: int,
    accelerator: str,
    channels_last: bool = False,
    checkpointing: bool = False,
) -> float:
    cfg = compose_cfg(
        "train",
        [f"model={model_name}", f"data.resolution={R}", f"model.generator.checkpoint_activations={checkpointing}"],
    )
    torch.manual_seed(0)
    model = instantiate(cfg.model)
    timer = BatchTimer(warmup)
    callbacks = [timer, ChannelsLast()] if channels_last else [timer]
    trainer = L.Trainer(
        accelerator=accelerator,
        devices=1,
        precision=precision,
        max_epochs=1,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
        callbacks=callbacks,
    )
    trainer.fit(model, train_dataloaders=DataLoader(batches(R, B, steps + warmup), batch_size=None))
    t = np.asarray(timer.times[warmup:])
    return 60.0 / float(np.median(t))


def _status_kb(key: str) -> int:
    return int(open("/proc/self/status").read().split(key + ":")[1].split()[0])


def run_one(spec: str, steps: int, warmup: int, accelerator: str, budget_gb: float) -> None:
    """Child process: one training configuration under an address-space limit of the memory
    it had at start plus ``budget_gb``; prints a JSON line (batches/min and peak RSS, or why
    it did not fit). An allocation past the limit fails inside torch, so nothing is killed."""
    import json
    import resource

    model, R, B, prec, ck = spec.split(",")
    if budget_gb > 0:
        limit = _status_kb("VmSize") * 1024 + int(budget_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        spm = steps_per_minute(model, int(R), int(B), prec, steps, warmup, accelerator, checkpointing=ck == "1")
        print(json.dumps({"batches_per_min": spm, "peak_gb": _status_kb("VmHWM") / 2**20}))
    except (RuntimeError, MemoryError) as exc:  # the allocator refuses past the limit
        print(
            json.dumps(
                {
                    "skipped": f"would not fit in {budget_gb:g} GB ({str(exc).splitlines()[0][:120]})",
                    "peak_gb": _status_kb("VmHWM") / 2**20,
                }
            )
        )


def measured(
    model: str, R: int, B: int, prec: str, checkpointing: bool, steps: int, warmup: int, gpu: bool, budget_gb: float
) -> str:
    """One configuration in a fresh process (its own peak memory), as a printable line."""
    import json

    spec = f"{model},{R},{B},{prec},{int(checkpointing)}"
    cmd = [
        sys.executable,
        __file__,
        "--one",
        spec,
        "--steps",
        str(steps),
        "--warmup",
        str(warmup),
        "--memory-budget-gb",
        str(budget_gb),
    ] + (["--gpu"] if gpu else [])
    res = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
    what = f"train {model:10s} {R}^3 batch {B} {prec:10s} checkpointing {'on ' if checkpointing else 'off'}"
    if not lines:
        return (
            f"{what}: failed (exit {res.returncode}): "
            f"{res.stderr.strip().splitlines()[-1] if res.stderr.strip() else ''}"
        )
    r = json.loads(lines[-1])
    if "skipped" in r:
        return f"{what}: skipped, {r['skipped']}; peak RSS {r['peak_gb']:.1f} GB before it stopped"
    return f"{what}: {r['batches_per_min']:6.2f} batches/min, peak RSS {r['peak_gb']:.1f} GB (budget {budget_gb:g} GB)"


def loader_ms_per_batch(R: int, B: int, n: int) -> float:
    """Median wall ms per batch of the real training loader (HDF5 file, num_workers=0)."""
    cfg = compose_cfg("train", [f"data.resolution={R}", f"data.batch_size={B}"])
    dm = instantiate(cfg.data)
    dm.setup("fit")
    it, ts = iter(dm.train_dataloader()), []
    for _ in range(n):
        t = time.perf_counter()
        next(it)
        ts.append(time.perf_counter() - t)
    return 1000 * float(np.median(ts))


FORWARD = """
import resource, time, torch, sys
from surrogates.config import compose_cfg, instantiate_safe
cfg = compose_cfg("train", ["model=" + sys.argv[1], "data.resolution=128"])
dev = torch.device(sys.argv[2])
G = instantiate_safe(cfg.model.generator).to(dev).eval()
s = torch.ones(1, 1, 128, 128, device=dev); U = torch.tensor([2.0], device=dev); a = torch.tensor([20.0], device=dev)
# current RSS, not the peak so far: a transient peak during start-up would hide the forward's
base = int(open("/proc/self/status").read().split("VmRSS:")[1].split()[0])
ts = []
with torch.no_grad():
    for _ in range(3):
        if dev.type == "cuda": torch.cuda.synchronize()
        t = time.perf_counter(); G(s, s, U, a)
        if dev.type == "cuda": torch.cuda.synchronize()
        ts.append(time.perf_counter() - t)
peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) / 1024
gpu = torch.cuda.max_memory_allocated() / 2**20 if dev.type == "cuda" else float("nan")
print(sorted(ts)[1], peak, gpu, sum(p.numel() for p in G.parameters()))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--gpu", action="store_true")
    ap.add_argument(
        "--resolutions", default="32,64", help='training resolutions to time, comma separated ("" for none)'
    )
    ap.add_argument("--threads", default="", help="also time these torch thread counts at 64^3 bf16 (e.g. 1,2)")
    ap.add_argument("--no-forward", action="store_true", help="skip the 128^3 forward timing")
    ap.add_argument(
        "--channels-last",
        action="store_true",
        help="also time channels-last-3d memory order at 64^3 bf16, beside the default, alternating",
    )
    ap.add_argument("--loader", action="store_true", help="time the real HDF5 training loader per batch at 64^3")
    ap.add_argument(
        "--memory-budget-gb",
        type=float,
        default=0.0,
        help="run each training configuration in its own process within this much memory "
        "(GB), report its peak RSS, and skip one that would not fit instead of being "
        "killed (0: in this process, no limit)",
    )
    ap.add_argument(
        "--checkpointing",
        choices=("off", "on", "both"),
        default="off",
        help="activation checkpointing of the 3D generators' blocks and attention",
    )
    ap.add_argument("--models", default="patchgan,gan2d3d_sa")
    ap.add_argument("--precisions", default="32-true,bf16-mixed")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--one", default="", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        return run_one(a.one, a.steps, a.warmup, "gpu" if a.gpu else "cpu", a.memory_budget_gb)
    acc = "gpu" if a.gpu else "cpu"
    dev = "cuda" if a.gpu else "cpu"
    print(
        f"device: {torch.cuda.get_device_name() if a.gpu else 'CPU'}, torch "
        f"{torch.__version__}, {torch.get_num_threads()} threads"
    )
    cks = {"off": (False,), "on": (True,), "both": (False, True)}[a.checkpointing]
    for R in (int(r) for r in a.resolutions.split(",") if r):
        for m in a.models.split(","):
            for prec in a.precisions.split(","):
                for ck in cks:
                    if a.memory_budget_gb > 0 or ck:
                        print(
                            measured(m, R, a.batch, prec, ck, a.steps, a.warmup, a.gpu, a.memory_budget_gb), flush=True
                        )
                        continue
                    spm = steps_per_minute(m, R, a.batch, prec, a.steps, a.warmup, acc)
                    print(
                        f"train {m:10s} {R}^3 batch {a.batch} {prec:10s}: {spm:6.1f} batches/min (median "
                        f"of {a.steps} batches), an epoch of 110 batches {110 / spm:.1f} min"
                    )
    base = torch.get_num_threads()
    for n in (int(t) for t in a.threads.split(",") if t):
        torch.set_num_threads(n)
        for m in ("patchgan", "gan2d3d_sa"):
            spm = steps_per_minute(m, 64, 4, "bf16-mixed", a.steps, a.warmup, acc)
            print(f"train {m:10s} 64^3 batch 4 bf16-mixed, {n} threads: {spm:6.1f} batches/min")
    torch.set_num_threads(base)
    if a.channels_last:
        for m in ("patchgan", "gan2d3d_sa"):
            runs = {False: [], True: []}
            for _ in range(2):  # alternate, so drift on a shared machine hits both alike
                for cl in (False, True):
                    runs[cl].append(steps_per_minute(m, 64, 4, "bf16-mixed", a.steps, a.warmup, acc, channels_last=cl))
            d, c = float(np.median(runs[False])), float(np.median(runs[True]))
            print(
                f"train {m:10s} 64^3 batch 4 bf16-mixed: default {d:6.1f}, channels-last-3d "
                f"{c:6.1f} batches/min (ratio {c / d:.2f})"
            )
    if a.loader:
        ms = loader_ms_per_batch(64, 4, max(a.steps, 10))
        print(f"data loader 64^3 batch 4 (HDF5, num_workers=0): {ms:.1f} ms per batch")
    for m in ("patchgan", "gan2d3d_sa") if not a.no_forward else ():
        res = subprocess.run([sys.executable, "-c", FORWARD, m, dev], capture_output=True, text=True, check=True)
        t, peak, gpu, n = res.stdout.split()
        extra = f", GPU peak {float(gpu):.0f} MiB" if a.gpu else ""
        print(
            f"forward {m:10s} 128^3 batch 1 fp32: {float(t):.2f} s (median of 3), peak RSS "
            f"increase {float(peak):.0f} MiB{extra}, {int(n) / 1e6:.2f} M parameters"
        )


if __name__ == "__main__":
    from modes import run_modes  # run as a script: benchmarks/ is on the path

    sys.exit(run_modes({"--gpu-check": "training_gpu", "--r1-memory": "training_r1"}, main))
