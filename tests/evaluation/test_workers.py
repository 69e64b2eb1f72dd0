"""evaluation.score.workers.retain_freed_memory: freed activations are reused, not faulted in again."""

import subprocess
import sys

import pytest

SNIPPET = """
import ctypes, resource, sys
import numpy as np
# transparent huge pages (THP 'always') would serve a fresh 8 MiB block in 4 faults instead of
# 2048, so whether the default allocator faults it in afresh could not be told: off for this process
ctypes.CDLL(None, use_errno=True).prctl(41, 1, 0, 0, 0)  # PR_SET_THP_DISABLE
from evaluation.score.workers import retain_freed_memory
print(retain_freed_memory(sys.argv[1] == "on"))
np.ones(2 << 20, np.float32)  # 8 MiB, as one 64^3 x 8-channel activation
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    a = np.ones(2 << 20, np.float32)
    del a
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> tuple[str, int]:
    out = subprocess.run(
        [sys.executable, "-c", SNIPPET, mode], check=True, capture_output=True, text=True
    ).stdout.split()
    return out[0], int(out[1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="mallopt is glibc's, on Linux")
def test_freed_blocks_are_reused_instead_of_faulted_in_again():
    set_on, on = _faults("on")
    set_off, off = _faults("off")
    assert set_on == "True" and set_off == "True"
    assert off >= 20 * 1000  # glibc's default: each 8 MiB block mapped afresh (2048 4-KiB pages)
    assert on < off / 20
