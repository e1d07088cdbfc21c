"""The process heap setting that keeps freed training activations for reuse."""

from __future__ import annotations

import ctypes

import torch

from models.memory import retain_freed_memory


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]


def _mmapped_bytes() -> int:
    mallinfo2 = ctypes.CDLL("libc.so.6").mallinfo2
    mallinfo2.restype = _MallInfo2
    return mallinfo2().hblkhd


def test_training_sized_tensors_come_from_the_heap_not_fresh_mappings():
    """After the heap setting, tensors below 32 MiB are carved from the heap, whose
    freed blocks are reused, instead of fresh mmap pages that fault in on first
    write (by default everything above 128 KiB at first)."""
    assert retain_freed_memory()
    before = _mmapped_bytes()
    alive = [torch.ones(n) for n in (200_000, 1 << 20, 5 << 20)]  # 0.8, 4 and 20 MiB
    assert _mmapped_bytes() == before, "a tensor below 32 MiB was mapped afresh"
    del alive
