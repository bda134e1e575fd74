"""Keep freed memory in the process, so large tensors do not fault in fresh pages.

glibc's malloc serves every block over its mmap threshold (at most 32 MB) with a fresh
`mmap` and hands it back to the kernel on `free`. A `cpu`-preset step allocates and frees
several such activations ([330, 32, 48, 48] f32 is 97 MB), so every step faulted in
~0.8 GB of zeroed pages again: ~100k page faults per second, a fifth of the training
process's CPU time in the kernel (measured, docs/BENCHMARKS.md "Training throughput").
With mmap off and no trimming, freed blocks stay in the heap and the next step reuses
them. The heap then keeps its high-water mark, which a training process holds anyway.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

# <malloc.h>
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4


def keep_freed_memory() -> bool:
    """Turn off glibc's mmap for large blocks and its heap trimming, for this process
    (threads included; a forked loader worker inherits it). False where the C library is
    not glibc (nothing changes there)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False  # musl and others: no mallopt
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    # trim threshold: the largest int, i.e. never give the heap's top back
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))
