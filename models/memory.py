"""Keep freed memory in the process heap, so training does not page-fault every step.

glibc serves allocations above its mmap threshold (128 KiB at first) with fresh
pages from the kernel and returns them when freed. A training step allocates
and frees activations of about 0.8 MB (768 rows x 256 float32), so every step
paid for several hundred page faults: the first write to each new page. With a
higher threshold, and no trimming of the heap's top, freed blocks are reused.
Measured on the study-sized ``ae_loss`` map: 136k page faults fell to 62k in
8 epochs, and an epoch took 10 to 28% less time (three alternating runs).

The setting is process-wide and only on glibc; it raises the resident memory
to the peak of what was allocated (tens of MB for a study map).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1  # mallopt parameters of glibc's malloc.h
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's largest allowed value on 64-bit systems
TRIM_THRESHOLD_BYTES = 1 << 30

_applied = False


def retain_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds once per process; True where it took effect."""
    global _applied
    if _applied:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # no C library to load, or one without mallopt
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # glibc returns 1 on success; other C libraries' stubs return 0
    _applied = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
                    and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    return _applied


def retains_freed_memory() -> bool:
    """Whether :func:`retain_freed_memory` has taken effect in this process."""
    return _applied
