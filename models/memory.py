"""Keep freed memory in the process heap while training, so a step does not page-fault.

glibc serves allocations above its mmap threshold with fresh pages and returns them when
freed, so every training step paid page faults for its activations; a higher threshold
and no trimming let freed blocks be reused. The setting is process-wide (glibc only) and
holds only inside :func:`freed_memory_retained`: on leaving, the thresholds and the kept
memory go back. The measurement: docs/performance.md, "models/memory.py".
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_M_TRIM_THRESHOLD = -1  # mallopt parameters of glibc's malloc.h
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's largest allowed value on 64-bit systems
TRIM_THRESHOLD_BYTES = 1 << 30
GLIBC_DEFAULT_THRESHOLD_BYTES = 128 << 10  # both thresholds' starting value in glibc

_lock = threading.Lock()
_depth = 0  # how many callers are inside freed_memory_retained (threads may train at once)


def _libc() -> ctypes.CDLL | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt.argtypes, libc.mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
        libc.malloc_trim.argtypes, libc.malloc_trim.restype = [ctypes.c_size_t], ctypes.c_int
    except (OSError, AttributeError):  # no C library to load, or one without glibc's malloc tuning
        return None
    return libc


def _set_thresholds(libc: ctypes.CDLL, mmap_bytes: int, trim_bytes: int) -> bool:
    # glibc returns 1 on success; other C libraries' stubs return 0
    return bool(libc.mallopt(_M_MMAP_THRESHOLD, mmap_bytes) and libc.mallopt(_M_TRIM_THRESHOLD, trim_bytes))


@contextmanager
def freed_memory_retained() -> Iterator[bool]:
    """Within: glibc reuses freed blocks of up to 32 MiB instead of mapping fresh pages.

    Yields whether the setting took effect (False off glibc). Nested and concurrent
    uses are counted: the last one out restores glibc's starting thresholds (128 KiB)
    and returns the heap's free pages to the kernel (``malloc_trim``).
    """
    global _depth
    libc = _libc()
    if libc is None:
        yield False
        return
    with _lock:
        applied = _set_thresholds(libc, MMAP_THRESHOLD_BYTES, TRIM_THRESHOLD_BYTES) if _depth == 0 else True
        _depth += applied
    try:
        yield applied
    finally:
        if applied:
            with _lock:
                _depth -= 1
                if _depth == 0:
                    _set_thresholds(libc, GLIBC_DEFAULT_THRESHOLD_BYTES, GLIBC_DEFAULT_THRESHOLD_BYTES)
                    libc.malloc_trim(0)


def retains_freed_memory() -> bool:
    """Whether some caller is inside :func:`freed_memory_retained` in this process."""
    return _depth > 0


def return_freed_memory() -> bool:
    """Give the heap's free pages back to the kernel now (``malloc_trim``), unless some
    caller retains them; False off glibc. After a one-off build (MuJoCo compiling a
    model with meshes frees tens of MB that glibc otherwise keeps)."""
    libc = _libc()
    if libc is None:
        return False
    with _lock:
        if _depth > 0:
            return False
        libc.malloc_trim(0)
    return True
