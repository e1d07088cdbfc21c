"""franky-sim as the robot: its server in a process of its own, as a real arm would be.

franky-sim speaks libfranka's network protocol on a loopback address, so franky
connects to it exactly as to a Franka; its MuJoCo backend simulates the arm and hand
at 1 kHz.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

READY = re.compile(r"Connect to the server using '([^']+)'")


@dataclass
class SimulatedFranka:
    """A running franky-sim server: ``host`` is what franky connects to."""

    host: str
    process: subprocess.Popen

    def reflex(self) -> None:
        """The robot stops with a Cartesian reflex, as at a collision (only a server started
        from :mod:`tests.app.robot.reflex_franky_sim`)."""
        self.process.send_signal(signal.SIGUSR1)

    def kill(self) -> None:
        """The robot's controller lost at once (a cable pulled, a crash)."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10)


def start_franky_sim(timeout_s: float = 60.0, reflexes: bool = False) -> SimulatedFranka:
    """franky-sim's server with its MuJoCo backend; ``reflexes``: the one that can also stop
    with a reflex (:mod:`tests.app.robot.reflex_franky_sim`)."""
    command = ([sys.executable, str(Path(__file__).with_name("reflex_franky_sim.py"))] if reflexes
               else [str(Path(sys.executable).with_name("franky-sim")), "--simulator", "mujoco"])
    process = subprocess.Popen(command, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, bufsize=1,
                               start_new_session=True)
    deadline, seen = time.monotonic() + timeout_s, []
    assert process.stdout is not None
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        seen.append(line)
        match = READY.search(line)
        if match:
            return SimulatedFranka(match.group(1), process)
    os.killpg(process.pid, signal.SIGKILL)
    raise RuntimeError(f"franky-sim did not start in {timeout_s} s; it printed: {''.join(seen)[-2000:]}")


@pytest.fixture
def franky_sim() -> Iterator[SimulatedFranka]:
    sim = start_franky_sim()
    try:
        yield sim
    finally:
        sim.kill()


@pytest.fixture
def reflex_franky_sim() -> Iterator[SimulatedFranka]:
    """franky-sim that stops with a reflex on :meth:`SimulatedFranka.reflex`."""
    sim = start_franky_sim(reflexes=True)
    try:
        yield sim
    finally:
        sim.kill()
