"""The control loop's thread: single-threaded BLAS, and a real-time priority where allowed.

NumPy's OpenBLAS starts worker threads for linear algebra and lets them spin
after each call. The loop's small solves (a 6 x 6 damped least squares, a map's
matrix products) gain nothing from them, and on a machine with two cores the
spinning workers starved the loop, the viser server and the relay: ticks of 80 to
160 ms (p99 82 ms), against a p99 of 3.7 ms with one BLAS thread (measured here,
mode switching, 5 s). OpenBLAS 0.3.27+ has a per-thread setting, so the loop
limits only its own thread and the rest of the process keeps its BLAS threads.
(Setting ``OPENBLAS_NUM_THREADS=1`` before NumPy loads does the same for the whole
process.)

With eight sessions on two cores, a loop that wakes up often finds both cores busy
(other sessions, viser threads, the server) and waits its turn: 13% missed
deadlines and a tick p99 of 30 ms (measured here). :func:`realtime_here` puts the
loop thread in the SCHED_FIFO class, ahead of every ordinary thread: 5.4% missed
(the machine's own floor: 4.7 to 5.2% of an idle thread's wake-ups came more than
8 ms late in the same runs) and a tick p99 of 5.7 ms. A loop sleeps after every
tick and gives up ticks when it falls behind, so it cannot hold a core, and
Linux's real-time throttling keeps 5% for the rest anyway. Without the right
(CAP_SYS_NICE or an RLIMIT_RTPRIO) the thread stays an ordinary one.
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
