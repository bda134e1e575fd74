"""awda.train.memory: freed memory stays in the process."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only"
)
def test_keep_freed_memory_stops_fresh_page_faults() -> None:
    """After the call, a step's large tensors reuse the previous step's pages (under
    glibc's defaults each one maps fresh zeroed pages: every page faults in again)."""
    probe = """
import resource, sys, torch
if sys.argv[1] == "keep":
    from awda.train.memory import keep_freed_memory
    assert keep_freed_memory()
def step():  # four activations above glibc's mmap threshold, freed at the end
    return sum(float(torch.ones(n << 20)[0]) for n in (16, 8, 24, 16))
step()
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    step()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0)
"""
    faults = {}
    for mode in ("glibc", "keep"):
        out = subprocess.run(
            [sys.executable, "-c", probe, mode], capture_output=True, text=True, check=True
        )
        faults[mode] = int(out.stdout.split()[-1])
    pages = 5 * 4 * (64 << 20) // 4096  # 5 steps of 256 MB
    assert faults["glibc"] > pages * 0.9, faults  # the defaults fault every page in again
    assert faults["keep"] < pages // 2, faults  # measured: a quarter (fragmentation)
