"""Peak memory of one discriminator step with R1 (the double-backward pass), per model and grid.

    python benchmarks/training.py --r1-memory [--resolutions 64,128] [--batch 4] [--limit-gb 20]

Each configuration runs in its own process (so each peak is its own): real volumes with
``requires_grad``, D forward under the math attention kernel (the only one with a double
backward), hinge + R1, backward. Prints the peak resident memory (VmHWM, GB) and the seconds
of the step. A configuration whose attention alone would exceed ``--limit-gb`` (tokens^2 x heads
x 4 bytes x 12 stored copies, the ratio measured at 64^3) is skipped with a message instead of
being killed by the kernel's OOM killer. ``uncapped`` is 2D3DGAN-SA's discriminator with its
attention at R/4 at any grid (before the 16^3-token cap).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time, torch
from torch.nn.attention import SDPBackend, sdpa_kernel
sys.path.insert(0, {root!r})
from surrogates.config import compose_cfg
from surrogates.config import instantiate_safe
from surrogates.models import losses as L
torch.set_num_threads(2)
model, R, B, cap = {model!r}, {R}, {B}, {cap!r}
cfg = compose_cfg(overrides=[f"model={{model}}", f"data.resolution={{R}}"])
d = dict(cfg.model.discriminator)
if model == "gan2d3d_sa":
    d["max_attention_resolution"] = cap
D = instantiate_safe(d)
hwm = lambda: int(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])  # kB, this process's own peak
base = hwm()
real = (1 + 0.01 * torch.randn(B, 1, R, R, R)).requires_grad_(True)
fake = 1 + 0.01 * torch.randn(B, 1, R, R, R)
s, a = torch.full((B,), 2.5), torch.full((B,), 25.0)
t0 = time.perf_counter()
with torch.autocast("cpu", dtype=torch.bfloat16):
    with sdpa_kernel(SDPBackend.MATH):
        rl = D(real, s, a)
    fl = D(fake, s, a)
    loss = L.hinge_d(rl, fl) + 0.5 * 4 * L.r1_penalty(real, rl)
loss.backward()
dt = time.perf_counter() - t0
peak = hwm()
print(json.dumps({{"peak_gb": peak / 1e6, "model_gb": base / 1e6, "seconds": dt}}))
"""


def attention_tokens(model: str, R: int, cap) -> int:
    side = (
        8 if model == "patchgan" else (R // 4 if cap is None else min(R // 4, cap))
    )  # PatchGAN: attention_resolution 8
    return side**3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks/training.py --r1-memory",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--resolutions", default="64,128")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--limit-gb", type=float, default=20.0)
    a = ap.parse_args(argv)
    from evaluation.report.timing import hardware_name

    print(f"hardware: {hardware_name()}; bf16 autocast, batch {a.batch}, one D step with R1")
    print("| model | grid | attention tokens | peak resident (GB) | step (s) |")
    print("|---|---|---|---|---|")
    for R in (int(r) for r in a.resolutions.split(",")):
        for model, cap, label in (
            ("patchgan", None, "PatchGAN GradNorm"),
            ("gan2d3d_sa", 16, "2D3DGAN-SA"),
            ("gan2d3d_sa", None, "2D3DGAN-SA uncapped (before)"),
        ):
            n = attention_tokens(model, R, cap)
            est = n * n * 4 * 12 * a.batch / 1e9
            if est > a.limit_gb:
                print(
                    f"| {label} | {R}^3 | {n} | skipped: attention alone ~{est:.0f} GB > --limit-gb {a.limit_gb:g} | |"
                )
                continue
            code = CHILD.format(root=str(ROOT), model=model, R=R, B=a.batch, cap=cap)
            r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
            if r.returncode:
                print(
                    f"| {label} | {R}^3 | {n} | failed: "
                    f"{r.stderr.strip().splitlines()[-1][:120] if r.stderr.strip() else r.returncode} "
                    "| |"
                )
                continue
            out = json.loads(r.stdout.strip().splitlines()[-1])
            print(f"| {label} | {R}^3 | {n} | {out['peak_gb']:.2f} | {out['seconds']:.1f} |")
    return 0
