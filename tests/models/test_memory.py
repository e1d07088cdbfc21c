"""The process heap setting that keeps freed training activations for reuse, while training."""

from __future__ import annotations

import ctypes
import os

import torch

from models.memory import freed_memory_retained, retains_freed_memory


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]


def _mmapped_bytes() -> int:
    mallinfo2 = ctypes.CDLL("libc.so.6").mallinfo2
    mallinfo2.restype = _MallInfo2
    return mallinfo2().hblkhd


def _resident_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _allocate_and_free_200_mib() -> None:
    """25 tensors of 8 MiB, each below the 32 MiB threshold, written and then freed."""
    blocks = [torch.ones(2 << 20) for _ in range(25)]
    del blocks


def test_training_sized_tensors_come_from_the_heap_only_while_the_setting_holds():
    """Inside the setting, tensors below 32 MiB are carved from the heap, whose freed
    blocks are kept for reuse, instead of fresh mmap pages that fault in on first
    write. On leaving it, the memory kept goes back to the kernel, and freed memory
    no longer stays."""
    assert not retains_freed_memory()
    with freed_memory_retained() as applied:
        assert applied and retains_freed_memory()
        before = _mmapped_bytes()
        alive = [torch.ones(n) for n in (200_000, 1 << 20, 5 << 20)]  # 0.8, 4 and 20 MiB
        assert _mmapped_bytes() == before, "a tensor below 32 MiB was mapped afresh"
        del alive
        start = _resident_bytes()
        _allocate_and_free_200_mib()
        kept = _resident_bytes() - start
        assert kept > 150 << 20, f"only {kept >> 20} MiB of the 200 freed stayed resident for reuse"
    assert not retains_freed_memory()
    returned = start + kept - _resident_bytes()
    assert returned > 150 << 20, f"only {returned >> 20} MiB went back to the kernel after training"
    start = _resident_bytes()
    _allocate_and_free_200_mib()  # glibc's own thresholds again: nothing freed stays resident
    assert _resident_bytes() - start < 50 << 20, "glibc's starting thresholds were not restored"


def test_nested_uses_keep_the_setting_until_the_outermost_ends():
    with freed_memory_retained():
        with freed_memory_retained() as inner:
            assert inner
            start = _resident_bytes()
            _allocate_and_free_200_mib()
        assert retains_freed_memory()
        assert _resident_bytes() - start > 150 << 20, "the inner exit returned the memory kept"
    assert not retains_freed_memory()
    assert _resident_bytes() - start < 50 << 20, "the outer exit kept the memory"
