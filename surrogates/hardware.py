"""Whether this CPU runs bf16 natively, and the training precision to use when it does not.

bf16 autocast is fast only where oneDNN has native bf16 kernels (AVX512-BF16 or AMX: recent Intel
Xeons). Elsewhere (an AVX2-only CPU such as an AMD EPYC of this project's CI class) every
convolution under bf16 autocast falls back to ATen's reference ``slow_conv3d``: measured on an
AVX2 EPYC, 2 threads, a 3x3x3 convolution 8 -> 16 channels at 64^3, batch 4, forward and
backward: 1.6 s in fp32, 31.9 s under bf16 autocast (20x slower). ``trainer.precision:
bf16-mixed`` (the shipped recipe, from an AMX Xeon) is therefore switched to ``32-true`` on such
a CPU, with a warning, unless ``allow_slow_bf16=true``.
"""

from __future__ import annotations

BF16_PRECISIONS = ("bf16-mixed", "bf16-true", "bf16")


def cpu_has_native_bf16() -> bool:
    """True where oneDNN runs bf16 natively on this CPU (AVX512-BF16 / AMX)."""
    import torch

    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a build without oneDNN: no fast bf16 either
        return False


def cpu_capability() -> str:
    import torch

    try:
        return str(torch.backends.cpu.get_cpu_capability())
    except AttributeError:
        return "unknown"


def training_precision(precision, accelerator, allow_slow_bf16: bool = False) -> tuple[str, str | None]:
    """(the precision to train in, a warning or None) for ``trainer.precision`` on ``accelerator``."""
    import torch

    p = str(precision)
    on_cpu = str(accelerator) == "cpu" or (str(accelerator) == "auto" and not torch.cuda.is_available())
    if p not in BF16_PRECISIONS or not on_cpu or allow_slow_bf16 or cpu_has_native_bf16():
        return p, None
    return "32-true", (
        f"trainer.precision={p}: this CPU (capability {cpu_capability()}) has no native bf16 "
        "(AVX512-BF16 or AMX), so every convolution under bf16 would take the reference kernel, "
        "about 20x slower than fp32 (surrogates/hardware.py); training in 32-true instead. "
        "Pass allow_slow_bf16=true to keep bf16."
    )


def eval_precision(precision, device: str) -> tuple[str, str | None]:
    """The same rule for ``eval.precision`` (prediction under autocast)."""
    p = str(precision)
    if p != "bf16-mixed" or not str(device).startswith("cpu") or cpu_has_native_bf16():
        return p, None
    return "32", (
        f"eval.precision=bf16-mixed: this CPU (capability {cpu_capability()}) has no native bf16, "
        "so prediction under bf16 would be many times slower than fp32; predicting in fp32 instead."
    )


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    import platform

    name = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            name = next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), name)
    except OSError:  # pragma: no cover
        pass
    return name


def hardware_name(device: str = "cpu") -> str:
    """The device a measurement ran on, in words: the GPU's name, or the CPU model and its cores."""
    import os

    if str(device).startswith("cuda"):
        import torch

        return torch.cuda.get_device_name(torch.device(device))
    return f"{cpu_model()} ({os.cpu_count()} logical CPUs)"


def hardware_description() -> str:
    """What trained a model, in words: the GPUs' count and name, or the CPU model with its cores."""
    import os

    import torch

    if torch.cuda.is_available():
        return f"{torch.cuda.device_count()} x {torch.cuda.get_device_name(0)}"
    return f"{cpu_model()}, {os.cpu_count()} logical CPUs, no GPU"
