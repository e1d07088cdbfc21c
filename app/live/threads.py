"""The control loop's thread: single-threaded BLAS, and a real-time priority where allowed.

OpenBLAS's spinning worker threads starved the loop on two cores, so the loop limits only
its own thread to one BLAS thread, and :func:`realtime_here` puts the loop thread in the
SCHED_FIFO class, ahead of every ordinary thread, where the process may (CAP_SYS_NICE or
an RLIMIT_RTPRIO). A loop sleeps after every tick, so it cannot hold a core.
The measurements behind both: docs/performance.md, "app/live/threads.py".
"""

from __future__ import annotations

import ctypes
import logging
import os
from pathlib import Path

log = logging.getLogger(__name__)

_SETTER = "openblas_set_num_threads_local"


def loaded_openblas() -> list[str]:
    """Paths of the OpenBLAS libraries loaded in this process (Linux; [] elsewhere)."""
    maps = Path("/proc/self/maps")
    if not maps.exists():
        return []
    paths = {line.split()[-1] for line in maps.read_text().splitlines()
             if "openblas" in line.lower() and line.split()[-1].startswith("/")}
    return sorted(paths)


def single_thread_blas_here() -> int:
    """Make the calling thread's BLAS calls single-threaded in every loaded OpenBLAS that
    supports it; returns how many libraries were set (0: none found, nothing changed)."""
    count = 0
    for path in loaded_openblas():
        try:
            setter = getattr(ctypes.CDLL(path), _SETTER)
        except (OSError, AttributeError):
            continue  # an older OpenBLAS: no per-thread setting
        setter.argtypes, setter.restype = [ctypes.c_int], ctypes.c_int
        setter(1)
        count += 1
    return count


_refusal_logged = False


def realtime_here(priority: int, what: str = "this thread") -> bool:
    """Ask for SCHED_FIFO ``priority`` (1-99) for the calling thread; True if granted. A
    refusal (no right, another OS) is logged once per process and changes nothing."""
    global _refusal_logged
    if not 1 <= priority <= 99:
        raise ValueError(f"a SCHED_FIFO priority is 1 to 99, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: the calling thread
        return True
    except (OSError, AttributeError) as exc:
        if not _refusal_logged:
            _refusal_logged = True
            log.info("%s runs at an ordinary priority (a real-time one was refused: %s); on a busy "
                     "machine it misses more deadlines", what, exc)
        return False
