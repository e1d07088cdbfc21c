"""franky-sim with one thing more that a real Franka does: a reflex (its own error stop).

franky-sim simulates no robot errors, so this server adds one as the robot's controller
reports it: on SIGUSR1 the running motion is aborted with a Cartesian reflex (as a
collision would do), the robot's state carries the error and the reflex mode, and
libfranka's automatic error recovery (franky's ``recover_from_errors``) clears it. All
of it goes over libfranka's network protocol, as from a real arm. Run as a script; it
prints franky-sim's "Connect to the server using '...'" line.
"""

from __future__ import annotations

import signal

from franky_sim import SimulationServer, simulation_server
from franky_sim.franka_robot_protocol import AutomaticErrorRecoveryCommand, MoveStatus, RobotCommand, RobotMode
from franky_sim.franka_robot_server import FrankaRobotServer
from franky_sim.franka_server import BaseCommand
from franky_sim.mujoco_simulator import MujocoSimulator

#: libfranka's error flags (franka::Errors): the 41 bits in their order; 7 is cartesian_reflex
ERROR_COUNT, CARTESIAN_REFLEX = 41, 7


class ReflexServer(FrankaRobotServer):
    """The robot's server; ``reflex_pending`` (set by the signal) stops it with a reflex."""

    reflex_pending = False
    in_reflex = False

    def _post_process_commands(self) -> None:
        if ReflexServer.reflex_pending:
            ReflexServer.reflex_pending = False
            self.in_reflex = True
            motion = self.current_motion_id
            self.stop_motion(send_preemption_signal=False)  # the arm holds where it is
            if motion:
                BaseCommand.send_response(self._tcp_socket, RobotCommand.kMove, motion, MoveStatus.kReflexAborted)
                self.reset_current_motion_id()
        super()._post_process_commands()

    @property
    def robot_state(self):  # noqa: ANN201 - franky-sim's FrankaRobotState
        state = super().robot_state
        if not self.in_reflex:
            return state
        flags = tuple(i == CARTESIAN_REFLEX for i in range(ERROR_COUNT))
        return state.replace(robot_mode=RobotMode.kReflex, errors=flags, reflex_reason=flags)


_recover = AutomaticErrorRecoveryCommand.handle


def _recover_from_reflex(command: AutomaticErrorRecoveryCommand, server: FrankaRobotServer) -> None:
    if isinstance(server, ReflexServer):
        server.in_reflex = False
    _recover(command, server)


def main() -> None:
    AutomaticErrorRecoveryCommand.handle = _recover_from_reflex
    simulation_server.FrankaRobotServer = ReflexServer
    signal.signal(signal.SIGUSR1, lambda *_: setattr(ReflexServer, "reflex_pending", True))
    with MujocoSimulator(enable_visualization=False) as sim:
        robot = sim.add_robot()
        with SimulationServer(sim) as server:
            print(f"Connect to the server using '{robot.hostname}' as the robot IP address", flush=True)
            server.run_forever()


if __name__ == "__main__":
    main()
