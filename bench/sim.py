"""The live loop's budget: physics, one control step, one viser frame, delivery to a client.

Measures, against the targets of the 60 Hz loop (docs/design.md section 3): physics as a
real-time factor (target >= 15x), one control step per controller (p99 <= 1 ms), one
viser frame (p99 <= 2 ms) and the frames a websocket client receives per second (>= 55).
What each includes: docs/performance.md, "bench/sim.py".
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import viser

from app.live.heap import freeze_long_lived
from app.sim.controllers import ActionMapControl, Controller, ModeSwitching
from app.sim.detectors import SubtaskMonitor
from app.sim.scene import SceneConfig
from app.sim.viewer.stream import SceneStream
from app.sim.viewer.wire import FrameLog
from app.sim.world import World

TARGETS = {"physics_rtf": 15.0, "control_step_p99_ms": 1.0, "viser_frame_p99_ms": 2.0, "client_fps": 55.0}
STUDY_VARIANTS = ("noah", "ae_loss", "scl")


def _ms(samples_s: list[float]) -> dict:
    a = np.asarray(samples_s) * 1e3
    return {"p50_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)), "mean_ms": float(a.mean()),
            "n": len(a)}


def circle_stick(t: float, period_s: float = 2.0, radius: float = 0.8) -> np.ndarray:
    """(2,) stick going round a circle, so the arm keeps moving without drifting off."""
    a = 2 * np.pi * t / period_s
    return radius * np.array([np.cos(a), np.sin(a)])


def scheduler_noise(ticks: int = 180) -> dict:
    """A fixed pure-Python workload (about 0.5 ms) once per 60 Hz tick, sleeping between:
    how much a loaded machine alone stretches a short task that follows a sleep."""
    def work() -> float:
        t0, x = time.perf_counter(), 0
        for i in range(15000):
            x += i * i
        return time.perf_counter() - t0

    times, next_tick = [], time.monotonic()
    for _ in range(ticks):
        times.append(work())
        next_tick += 1 / 60
        time.sleep(max(0.0, next_tick - time.monotonic()))
    return _ms(times)


def physics(scene: SceneConfig, steps: int) -> dict:
    """Control steps (8 substeps each) with zero input: the arm holds, the contents rest."""
    world = World(scene)
    zero = np.zeros(7)
    for _ in range(30):
        world.step(zero)
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        world.step(zero)
        times.append(time.perf_counter() - t0)
    out = {"spheres": scene.n_spheres, "substeps": world.substeps, **_ms(times)}
    out["rtf_p50"] = world.dt * 1e3 / out["p50_ms"]
    out["rtf_p99"] = world.dt * 1e3 / out["p99_ms"]
    out["rtf_mean"] = world.dt * 1e3 / out["mean_ms"]
    return out


def physics_in_use(seed: int = 0) -> dict:
    """Control steps while the scripted demonstrator grabs, carries, pours and drops the cup:
    the contents are awake and moving (at rest they sleep, and cost nothing)."""
    from app.sim.demonstrator import Demonstrator

    world = World()
    step, times = world.step, []

    def timed(joint_velocity: np.ndarray) -> None:
        t0 = time.perf_counter()
        step(joint_velocity)
        times.append(time.perf_counter() - t0)

    world.step = timed  # type: ignore[method-assign]
    Demonstrator(world).run(seed)
    out = {"steps": len(times), **_ms(times)}
    out["rtf_p50"] = world.dt * 1e3 / out["p50_ms"]
    out["rtf_p99"] = world.dt * 1e3 / out["p99_ms"]
    out["rtf_mean"] = world.dt * 1e3 / out["mean_ms"]
    return out


def study_maps() -> dict[str, object]:
    """A deployed map per study variant, trained one epoch on synthetic 7-D data (its speed,
    not its quality, is measured)."""
    from models.data import prepare_tuples
    from models.deploy import deploy
    from models.synthetic import linear_map_demonstrations
    from models.training import TrainConfig, train_ensemble

    splits = prepare_tuples(linear_map_demonstrations(8, 100, seed=0))
    return {v: deploy(train_ensemble(v, [splits], [0], TrainConfig(epochs=1), progress=False)[0])
            for v in STUDY_VARIANTS}


def control_step(world: World, controller: Controller, steps: int) -> dict:
    """Controller + detectors per control step (the physics between them is not timed)."""
    world.reset_scene()
    monitor = SubtaskMonitor(world)
    ctrl, det, both = [], [], []
    for k in range(steps):
        stick = circle_stick(k * world.dt)
        t0 = time.perf_counter()
        v = controller.joint_velocity(world, stick)
        t1 = time.perf_counter()
        monitor.update()
        t2 = time.perf_counter()
        ctrl.append(t1 - t0)
        det.append(t2 - t1)
        both.append(t2 - t0)
        world.step(v)
    return {**_ms(both), "controller": _ms(ctrl), "detectors": _ms(det)}


def _client(port: int, seconds: float) -> subprocess.Popen:
    """A websocket client in a process of its own, as a browser would be (decoding frames
    in this process would compete with the server for the GIL)."""
    proc = subprocess.Popen([sys.executable, "-m", "app.sim.viewer.wire", f"ws://127.0.0.1:{port}", str(seconds)],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    if not line.strip().startswith('{"connected"'):
        proc.kill()
        raise RuntimeError(f"the websocket client could not connect to the viser server ({line!r})")
    return proc


def stream_to_client(world: World, seconds: float, public_api: bool = False) -> dict:
    """The loop at the control rate (step, push) with one websocket client watching;
    ``public_api``: the poses through viser's public setters and ``atomic()``/``flush()``
    only (the reference for the stream's fast path)."""
    world.reset_scene()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        stream = SceneStream(server, world)
        if public_api:
            stream.writer.fast = False
        controller = ModeSwitching()
        client = _client(server.get_port(), seconds + 2.0)
        time.sleep(1.0)  # the scene's replay (meshes) reaches the client first
        freeze_long_lived()  # as a live session does after its world and viewer are built
        pushes, cpu, bodies, late = [], [], [], 0
        start = next_tick = time.monotonic()
        k = 0
        while time.monotonic() - start < seconds:
            world.step(controller.joint_velocity(world, circle_stick(k * world.dt)))
            t0, c0 = time.perf_counter(), time.thread_time()
            bodies.append(stream.push())
            pushes.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            k += 1
            next_tick += world.dt
            wait = next_tick - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            else:
                late += 1
        end = time.monotonic()
        out, _ = client.communicate(timeout=seconds + 30)
    finally:
        server.stop()
    received = json.loads(out.strip().splitlines()[-1])
    log = FrameLog(arrivals=received["arrivals"], pose_counts=received["pose_counts"])
    return {"push": {**_ms(pushes), "cpu": _ms(cpu), "bodies_per_push_mean": float(np.mean(bodies)),
                     "moving_bodies": len(stream.moving_ids)},
            "client": {"seconds": end - start, "pushes_per_s": k / (end - start),
                       "pose_frames_per_s": log.pose_frames_per_s(start, end),
                       "frames_received": len(log.arrivals), "late_ticks": late}}


def _row(name: str, p50: str, p99: str, target: str, ok: bool | None) -> None:
    mark = "" if ok is None else ("ok" if ok else "MISSED")
    print(f"{name:<42s} {p50:>10s} {p99:>10s}  {target:<14s} {mark}")


def run(physics_steps: int = 600, control_steps: int = 600, stream_seconds: float = 5.0,
        maps: Callable[[], dict] = study_maps) -> dict:
    result: dict = {"targets": TARGETS, "machine": {"cpus": os.cpu_count(), "load_average": os.getloadavg(),
                                                    "noise": scheduler_noise()}}
    full = physics(SceneConfig(), physics_steps)
    empty = physics(SceneConfig(n_spheres=0), physics_steps)
    result["physics"] = {"with_contents": full, "without_contents": empty, "in_use": physics_in_use()}
    world = World()
    controllers: dict[str, Controller] = {"mode_switching": ModeSwitching()}
    controllers.update({v: ActionMapControl(m) for v, m in maps().items()})
    result["control_step"] = {name: control_step(world, c, control_steps) for name, c in controllers.items()}
    result["stream"] = stream_to_client(world, stream_seconds)
    result["stream_public_api"] = stream_to_client(world, stream_seconds, public_api=True)

    print(f"{'measure':<42s} {'p50':>10s} {'p99':>10s}  {'target':<14s}")
    for key, label in (("with_contents", f"physics RTF, {full['spheres']} spheres in the cup"),
                       ("in_use", "  while the cup is carried and poured"),
                       ("without_contents", "physics RTF, no contents (reference)")):
        r, judged = result["physics"][key], key == "with_contents"
        _row(label, f"{r['rtf_p50']:.1f}x", f"{r['rtf_p99']:.1f}x", ">= 15x (p50)" if judged else "",
             r["rtf_p50"] >= TARGETS["physics_rtf"] if judged else None)
    for name, r in result["control_step"].items():
        _row(f"control step + detectors, {name}", f"{r['p50_ms']:.3f} ms", f"{r['p99_ms']:.3f} ms",
             "p99 <= 1 ms", r["p99_ms"] <= TARGETS["control_step_p99_ms"])
    push, client = result["stream"]["push"], result["stream"]["client"]
    _row(f"viser frame (push, {push['bodies_per_push_mean']:.1f} bodies)", f"{push['p50_ms']:.3f} ms",
         f"{push['p99_ms']:.3f} ms", "p99 <= 2 ms", push["p99_ms"] <= TARGETS["viser_frame_p99_ms"])
    _row("  its CPU time (no waits for the GIL/cpu)", f"{push['cpu']['p50_ms']:.3f} ms",
         f"{push['cpu']['p99_ms']:.3f} ms", "(reference)", None)
    public = result["stream_public_api"]["push"]
    _row("  viser's public setters only (reference)", f"{public['p50_ms']:.3f} ms", f"{public['p99_ms']:.3f} ms",
         f"{public['p99_ms'] / max(push['p99_ms'], 1e-9):.1f}x p99", None)
    _row("client pose frames per s", f"{client['pose_frames_per_s']:.1f}", "", ">= 55",
         client["pose_frames_per_s"] >= TARGETS["client_fps"])
    noise = result["machine"]["noise"]
    _row("machine noise: fixed task after a sleep", f"{noise['p50_ms']:.3f} ms", f"{noise['p99_ms']:.3f} ms",
         "(reference)", None)
    print(f"(loop pushed {client['pushes_per_s']:.1f}/s, {client['late_ticks']} late ticks; "
          f"load average {result['machine']['load_average'][0]:.2f} on {result['machine']['cpus']} cpus)")
    return result
