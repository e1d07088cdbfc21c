"""Where one live session's CPU goes: per-thread CPU time per control tick of a real
:class:`~app.live.runtime.SessionRuntime` (its world, map controller and viser server) with a
websocket client watching from another process, as a participant's view does.

The loop runs on a manual clock at a 60 Hz pace from this thread, a 60 Hz stick going round
a circle fed to it before each tick, after a warm-up long enough for the cup's contents to
fall asleep as they do in a trial. Printed per round and as medians: the CPU of the loop's
thread (the input's parsing included, which a worker does on its receiving thread) and of
every other thread (viser's event loop, which serialises and sends the frames), in ms per
tick, from ``/proc/self/task``. To compare two versions of the code, run it in each
checkout, alternating (``PYTHONPATH=<checkout> python -m bench.tick_cpu``): the rounds and
medians absorb this machine's drift. More: docs/performance.md, "bench/tick_cpu.py".
"""

from __future__ import annotations

import argparse
import math
import os
import threading
import time

import numpy as np

from app.live import Condition, SessionRuntime
from app.live.clock import ManualClock
from app.pilot.page_input import input_frame
from bench.sim import _client

HZ = 60.0


class _Discard:
    """A sample sink that keeps nothing (a worker pickles its samples to the server instead)."""

    def append(self, trial_id: int, sample: object) -> None:
        pass


def thread_cpu_s() -> dict[int, float]:
    """CPU time [s] of each thread of this process, by native thread id."""
    ticks_per_s = os.sysconf("SC_CLK_TCK")
    out = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rpartition(")")[2].split()
        except OSError:  # the thread ended
            continue
        out[int(tid)] = (int(fields[11]) + int(fields[12])) / ticks_per_s  # utime + stime
    return out


def run(rounds: int = 5, ticks: int = 600, warmup_ticks: int = 700) -> dict[str, list[float]]:
    """``rounds`` of ``ticks`` ticks each; returns the per-round ms per tick of the loop's
    thread, the other threads, and the tick's wall time p50 and p99."""
    runtime = SessionRuntime(sink=_Discard(), name="bench", clock=ManualClock())
    client = _client(runtime.port, (rounds * ticks + warmup_ticks) / HZ + 60.0)
    try:
        time.sleep(1.5)  # the scene's replay (meshes) reaches the client first
        channel = runtime.open_input()
        started = runtime.start_trial(1, 1e6, Condition.mode_switching())
        runtime.step()
        started.result(0)
        count = 0

        def drive(n: int) -> list[float]:
            nonlocal count
            walls, next_tick = [], time.monotonic()
            for _ in range(n):
                count += 1
                a = 2 * math.pi * count / HZ / 2.0  # once round in 2 s
                channel.receive(input_frame(count, (0.8 * math.cos(a), 0.8 * math.sin(a)), t_ms=1000.0 * count / HZ))
                t0 = time.perf_counter()
                runtime.step()
                walls.append(time.perf_counter() - t0)
                next_tick += 1 / HZ
                time.sleep(max(0.0, next_tick - time.monotonic()))
            return walls

        drive(warmup_ticks)
        loop_tid = threading.get_native_id()
        out: dict[str, list[float]] = {"loop_ms": [], "other_threads_ms": [], "tick_p50_ms": [], "tick_p99_ms": []}
        for r in range(rounds):
            before = thread_cpu_s()
            walls = drive(ticks)
            after = thread_cpu_s()
            loop = (after[loop_tid] - before[loop_tid]) / ticks * 1e3
            other = sum(v - before.get(t, 0.0) for t, v in after.items() if t != loop_tid) / ticks * 1e3
            p50, p99 = np.percentile(walls, [50, 99]) * 1e3
            for key, value in zip(out, (loop, other, p50, p99)):
                out[key].append(float(value))
            print(f"round {r + 1}: loop thread {loop:.3f} ms/tick, other threads {other:.3f} ms/tick, "
                  f"tick wall p50 {p50:.3f} p99 {p99:.3f} ms", flush=True)
    finally:
        runtime.close()
        client.kill()
    med = {k: float(np.median(v)) for k, v in out.items()}
    print(f"median of {rounds}: loop {med['loop_ms']:.3f} + other threads {med['other_threads_ms']:.3f} = "
          f"{med['loop_ms'] + med['other_threads_ms']:.3f} ms of CPU per tick; tick wall p50 "
          f"{med['tick_p50_ms']:.3f}, p99 {med['tick_p99_ms']:.3f} ms")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--ticks", type=int, default=600, help="ticks per round (600: 10 s)")
    args = parser.parse_args()
    run(args.rounds, args.ticks)


if __name__ == "__main__":
    main()
