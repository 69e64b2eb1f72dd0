"""The CPU inference engine: numba and oneDNN kernels that replace parts of the torch models'
forward (and SSIM's filters) in float32 inference on a CPU, with the same numbers to float32
rounding. Modules: ``channels_last`` (convolution blocks kept channels-last, GroupNorm
statistics, the one-channel output convolution, x2 resize), ``subpixel`` (a convolution of an
upsampled field folded into the low-resolution one), ``attention`` (narrow-head attention),
``separable`` (SSIM's Gaussian filter and map). ``surrogates/networks/`` is plain torch:
``install.install_cpu_kernels`` swaps the kernels into a built model (every Lightning module of
the project calls it when it is built), leaving its parameters and state-dict keys as they are.

**One switch** turns every one of them off, so the models run their plain torch forward and SSIM
its torch filters: ``eval.cpu_kernels=false`` for ``evaluate.py``, the environment variable
``WAKEPLAN_CPU_KERNELS=0`` for library use (read when a kernel is asked, inherited by worker
processes), or ``with cpu_kernels(False):`` in code. Training never takes these paths (they need
no gradient and no autocast). The per-kernel switches (``channels_last.aten_dispatch`` and the
like) stay for the before/after timings of ``benchmarks/prediction.py``.
"""

from __future__ import annotations

import contextlib
import os

ENV = "WAKEPLAN_CPU_KERNELS"
_FORCED: list[bool] = []
_OFF = {"0", "false", "no", "off"}


def enabled() -> bool:
    """Whether the CPU kernels may run: the innermost :func:`cpu_kernels` block, else the
    environment variable (anything but 0/false/no/off, or unset: on)."""
    if _FORCED:
        return _FORCED[-1]
    return os.environ.get(ENV, "1").strip().lower() not in _OFF


@contextlib.contextmanager
def process_setting(on: bool):
    """Within this block the variable says ``on`` (for this process and the worker processes it
    starts); its earlier value comes back after."""
    if not isinstance(on, bool):
        raise ValueError(f"cpu_kernels: expected true or false, got {on!r}")
    before = os.environ.get(ENV)
    os.environ[ENV] = "1" if on else "0"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = before


@contextlib.contextmanager
def cpu_kernels(on: bool):
    """Within this block the kernels are on (True) or off (False), whatever the variable says."""
    _FORCED.append(bool(on))
    try:
        yield
    finally:
        _FORCED.pop()
