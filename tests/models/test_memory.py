"""The process heap setting that keeps freed training activations for reuse, while training.

glibc's heap depends on everything the process allocated before, so each check runs in
a fresh Python process (the test suite's own heap is full of earlier tests' free blocks).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

_PROBE_PRELUDE = textwrap.dedent('''
    import ctypes, json, os
    import torch
    from models.memory import freed_memory_retained, retains_freed_memory

    class MallInfo2(ctypes.Structure):
        _fields_ = [(n, ctypes.c_size_t) for n in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks",
            "keepcost")]

    def mmapped_bytes():
        f = ctypes.CDLL("libc.so.6").mallinfo2
        f.restype = MallInfo2
        return f().hblkhd

    def resident_bytes():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    def resident_after_200_mib_freed():
        """Resident growth (bytes) after 25 tensors of 8 MiB (below the 32 MiB threshold)
        are written and freed."""
        start = resident_bytes()
        blocks = [torch.ones(2 << 20) for _ in range(25)]
        del blocks
        return resident_bytes() - start

    def mapped_afresh_beyond_the_heap():
        """Bytes mapped afresh while 1 MiB tensors are alive: 100 MiB more than the
        heap's free blocks hold, so some must come from past them."""
        f = ctypes.CDLL("libc.so.6").mallinfo2
        f.restype = MallInfo2
        free, mapped = f().fordblks, mmapped_bytes()
        alive = [torch.ones(1 << 18) for _ in range(free // (1 << 20) + 100)]
        grown = mmapped_bytes() - mapped
        del alive
        return grown
''')


def _probe(body: str) -> dict:
    """Run body after the prelude in a fresh interpreter; it prints one JSON object."""
    done = subprocess.run([sys.executable, "-c", _PROBE_PRELUDE + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


MIB = 1 << 20


def test_training_sized_tensors_come_from_the_heap_only_while_the_setting_holds():
    """Inside the setting, tensors below 32 MiB are carved from the heap, whose freed
    blocks are kept for reuse, instead of fresh mmap pages that fault in on first
    write. On leaving it, the memory kept goes back to the kernel and glibc's own
    thresholds hold again."""
    r = _probe('''
        out = {"before": retains_freed_memory()}
        with freed_memory_retained() as applied:
            out["applied"], out["inside"] = applied, retains_freed_memory()
            mapped = mmapped_bytes()
            alive = [torch.ones(n) for n in (200_000, 1 << 20, 5 << 20)]  # 0.8, 4 and 20 MiB
            out["mapped_afresh"] = mmapped_bytes() - mapped
            del alive
            out["kept"] = resident_after_200_mib_freed()
            end_inside = resident_bytes()
        out["after"] = retains_freed_memory()
        out["returned"] = end_inside - resident_bytes()
        out["mapped_beyond_the_heap"] = mapped_afresh_beyond_the_heap()
        print(json.dumps(out))
    ''')
    assert not r["before"] and r["applied"] and r["inside"] and not r["after"]
    assert r["mapped_afresh"] == 0, "a tensor below 32 MiB was mapped afresh"
    assert r["kept"] > 150 * MIB, f"only {r['kept'] // MIB} MiB of the 200 freed stayed resident for reuse"
    assert r["returned"] > 150 * MIB, f"only {r['returned'] // MIB} MiB went back to the kernel after training"
    # glibc's starting threshold (128 KiB) again: past the heap's free blocks, 1 MiB
    # tensors are mapped afresh (under the setting the heap would grow instead)
    assert r["mapped_beyond_the_heap"] > 50 * MIB, "glibc's starting thresholds were not restored"


def test_nested_uses_keep_the_setting_until_the_outermost_ends():
    r = _probe('''
        with freed_memory_retained():
            with freed_memory_retained() as inner:
                kept = resident_after_200_mib_freed()
            out = {"inner": inner, "between": retains_freed_memory(), "kept": kept}
            end_inside = resident_bytes()
        out["after"] = retains_freed_memory()
        out["returned"] = end_inside - resident_bytes()
        print(json.dumps(out))
    ''')
    assert r["inner"] and r["between"] and not r["after"]
    assert r["kept"] > 150 * MIB
    assert r["returned"] > 150 * MIB, "the outer exit kept the memory"
