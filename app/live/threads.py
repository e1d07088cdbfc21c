"""Single-threaded BLAS for the control loop's thread.

NumPy's OpenBLAS starts worker threads for linear algebra and lets them spin
after each call. The loop's small solves (a 6 x 6 damped least squares, a map's
matrix products) gain nothing from them, and on a machine with two cores the
spinning workers starved the loop, the viser server and the relay: ticks of 80 to
160 ms (p99 82 ms), against a p99 of 3.7 ms with one BLAS thread (measured here,
mode switching, 5 s). OpenBLAS 0.3.27+ has a per-thread setting, so the loop
limits only its own thread and the rest of the process keeps its BLAS threads.
(Setting ``OPENBLAS_NUM_THREADS=1`` before NumPy loads does the same for the whole
process.)
"""

from __future__ import annotations

import ctypes
import logging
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
