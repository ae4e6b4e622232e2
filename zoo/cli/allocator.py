"""The C allocator told to keep freed memory (config key `keep_freed_memory`).

PyTorch's CPU tensors come from the C library's `malloc`. glibc serves a block of 32 MiB or more (one of
DenseNet's 16-channel 64 x 64 feature maps of a 128-patch step) with its own `mmap` and unmaps it when it is
freed, and trims the freed top of its heap, so every training step maps its activations afresh and the
kernel zeroes each page again on first touch: tens of thousands of page faults a step. With no `mmap` for
large blocks and no trimming of the heap, freed blocks are reused from one step to the next; the process
then holds what its largest step used (docs/results.md has the measured step times and peak memory).
"""
from __future__ import annotations

import ctypes
import platform

M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4  # mallopt parameters (malloc.h)


def keep_freed_memory() -> bool:
    """Make glibc's `malloc` reuse freed memory instead of returning it to the kernel, for the rest of this
    process and the processes it forks (not those it spawns); threads other than the main one still map
    blocks larger than their 64 MiB heaps. True where glibc accepted both settings; False, and nothing
    changed, where the C library is not glibc (an allocator preloaded in its place ignores them)."""
    if platform.libc_ver()[0] != "glibc":
        return False
    mallopt = ctypes.CDLL(None).mallopt
    return bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, 2**31 - 1))
