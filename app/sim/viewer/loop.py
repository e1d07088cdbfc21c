"""The local viewer's loop: the world at its control rate, driven from the page.

Each tick drains the page's requests and applies them (the only place that acts on
the world), runs the controller on the held stick, steps the world, checks the
subtasks, pushes one frame of poses and refreshes the status text.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import viser

from app.sim.controllers import Controller
from app.sim.detectors import SubtaskMonitor
from app.sim.viewer.controls import ControlPanel, Request, Status
from app.sim.viewer.stream import SceneStream
from app.sim.world import World

MAX_LAG_TICKS = 5  # behind by more than this many periods: skip ahead instead of catching up


@dataclass
class ViewerLoop:
    """One world, its controller and monitor, the stream and panel that show them."""

    world: World
    controller: Controller
    monitor: SubtaskMonitor
    stream: SceneStream
    panel: ControlPanel
    stick: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) held until the next request
    ticks: int = 0

    def apply(self, request: Request) -> None:
        """Carry out one queued request on the world."""
        if request.kind == "stick":
            self.stick = np.clip(np.asarray(request.stick, dtype=np.float64), -1.0, 1.0)
        elif request.kind == "gripper":
            self.world.toggle_gripper()
        elif request.kind == "reset_arm":
            self.world.reset_arm()
        elif request.kind == "reset_scene":
            self.world.reset_scene()
            self.monitor.reset()
        elif request.kind == "next_mode":
            self.controller.next_mode()
        else:
            raise ValueError(f"unknown request {request.kind!r}")

    def status(self) -> Status:
        return Status(self.controller.mode, self.monitor.done, self.world.gripper_closed,
                      self.world.is_resetting, self.world.time)

    def tick(self) -> None:
        """One control period of work (not including the wait for the next one)."""
        for request in self.panel.drain():
            self.apply(request)
        self.world.step(self.controller.joint_velocity(self.world, self.stick))
        self.monitor.update()
        self.stream.push()
        self.panel.show(self.status())
        self.ticks += 1

    def run(self, seconds: float | None = None) -> int:
        """Tick at the world's control rate for ``seconds`` of wall time (None: until
        interrupted); returns the number of ticks it ran."""
        period = self.world.dt
        first = self.ticks
        start = time.perf_counter()
        deadline = start
        while seconds is None or time.perf_counter() - start < seconds:
            self.tick()
            deadline += period
            wait = deadline - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            elif -wait > MAX_LAG_TICKS * period:
                deadline = time.perf_counter()
        return self.ticks - first


def open_viewer(world: World, controller: Controller, *, host: str = "127.0.0.1",
                port: int = 8080) -> tuple[viser.ViserServer, ViewerLoop]:
    """A viser server (``port`` 0: any free port) showing ``world`` with the page controls,
    and the loop that runs it. The caller stops the server (``server.stop()``)."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        stream = SceneStream(server, world)
        panel = ControlPanel(server, has_modes=controller.mode is not None)
        loop = ViewerLoop(world, controller, SubtaskMonitor(world), stream, panel)
    except BaseException:
        server.stop()
        raise
    return server, loop
