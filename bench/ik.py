"""The live loop's inverse kinematics step, side by side: the project's damped least squares
(``app.sim.ik``, what mode switching runs every control step) and mink's differential IK
(``mink.solve_ik``: a frame task and a posture task as one QP with joint position and
velocity limits, solved by daqp), on the same states and the same commanded twists.

For random arm states and a twist at the mode-switching speeds, it reports each one's time
per step, the error of the twist it achieves and its largest joint velocity, with BLAS
single-threaded as in the control loop. ``python -m bench.ik [--states 200] [--json OUT]``.
What each figure is: docs/performance.md, "bench/ik.py".
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import mujoco
import numpy as np

try:
    import mink
except ImportError as exc:  # an optional extra: the product does not use mink
    raise SystemExit("bench/ik.py measures mink, an optional dependency: pip install -e '.[bench]' "
                     "(scripts/setup.sh installs it)") from exc

from app.live.threads import single_thread_blas_here
from app.sim.controllers import ModeSwitching
from app.sim.ik import dls_velocity, site_jacobian
from app.sim.robot import EE_SITE
from app.sim.world import World

DT = 1.0 / 60.0  # the control period [s]
VELOCITY_LIMIT = 1.0  # [rad/s] per arm joint, for mink's VelocityLimit


def _median_step_us(step: Callable[[int], object], n: int, rounds: int = 5) -> float:
    for i in range(min(n, 50)):
        step(i)
    means = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for i in range(n):
            step(i)
        means.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(means))


def run(states: int = 200, seed: int = 0) -> dict:
    single_thread_blas_here()  # as in the control loop's thread (app.live.threads)
    world = World()
    model, data = world.model, world.data
    arm = world.arm_dof_adr
    rng = np.random.default_rng(seed)
    lower, upper = model.jnt_range[model.dof_jntid[arm]].T
    qs = rng.uniform(lower + 0.1, upper - 0.1, size=(states, len(arm)))
    control = ModeSwitching()
    twists = np.zeros((states, 6))
    twists[:, :3] = rng.normal(size=(states, 3))
    twists[:, :3] *= control.linear_speed / np.linalg.norm(twists[:, :3], axis=1, keepdims=True)

    def set_state(i: int) -> None:
        data.qpos[world.arm_qpos_adr] = qs[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)

    def ours(i: int) -> np.ndarray:
        jac = site_jacobian(model, data, world.ee_site, arm)
        return dls_velocity(jac, twists[i], control.damping)

    config = mink.Configuration(model)
    frame = mink.FrameTask(EE_SITE, "site", position_cost=1.0, orientation_cost=1.0)
    posture = mink.PostureTask(model, cost=1e-3)
    posture.set_target(data.qpos.copy())
    names = [model.joint(int(j)).name for j in model.dof_jntid[arm]]
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, {n: VELOCITY_LIMIT for n in names})]

    def theirs(i: int) -> np.ndarray:
        config.update(data.qpos)
        now = config.get_transform_frame_to_world(EE_SITE, "site")
        v, w = twists[i, :3], twists[i, 3:]
        target = mink.SE3.from_rotation_and_translation(mink.SO3.exp(w * DT) @ now.rotation(),
                                                        now.translation() + v * DT)
        frame.set_target(target)
        return mink.solve_ik(config, [frame, posture], DT, solver="daqp", damping=1e-3, limits=limits)[arm]

    errors: dict[str, list[float]] = {"ours": [], "mink": []}
    peaks: dict[str, float] = {"ours": 0.0, "mink": 0.0}
    for i in range(states):
        set_state(i)
        jac = site_jacobian(model, data, world.ee_site, arm)
        for name, fn in (("ours", ours), ("mink", theirs)):
            qd = fn(i)
            errors[name].append(float(np.linalg.norm(jac @ qd - twists[i])))
            peaks[name] = max(peaks[name], float(np.abs(qd).max()))

    def timed(fn: Callable[[int], np.ndarray]) -> Callable[[int], object]:
        def step(i: int) -> object:
            set_state(i)
            return fn(i)
        return step

    state_only = _median_step_us(set_state, states)
    ours_us = _median_step_us(timed(ours), states) - state_only
    mink_us = _median_step_us(timed(theirs), states) - state_only
    ratio = mink_us / ours_us
    error_median = {k: float(np.median(v)) for k, v in errors.items()}
    out = {"states": states, "ours_us": ours_us, "mink_us": mink_us, "ratio": ratio,
           "twist_error_median": error_median,
           "peak_joint_velocity": peaks, "velocity_limit": VELOCITY_LIMIT}
    print(f"IK step, {states} states: ours (DLS) {ours_us:.1f} us, mink (QP, daqp) {mink_us:.1f} us: "
          f"{ratio:.1f}x")
    print(f"  twist error |J qdot - twist|, median: ours {error_median['ours']:.2e}, "
          f"mink {error_median['mink']:.2e}")
    print(f"  largest joint velocity: ours {peaks['ours']:.2f} rad/s, mink {peaks['mink']:.2f} rad/s "
          f"(mink's limit {VELOCITY_LIMIT} rad/s)")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.ik", description=__doc__.split("\n\n")[0])
    p.add_argument("--states", type=int, default=200)
    p.add_argument("--json", help="write the figures to this file")
    args = p.parse_args(argv)
    out = run(args.states)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
