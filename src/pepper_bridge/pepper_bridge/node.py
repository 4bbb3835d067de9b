"""pepper_bridge node: ``/socialdqn/action`` and episode requests in, the action lifecycle out."""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile
from socialdqn_common import topics
from socialdqn_common.messages import parse_message, to_message
from socialdqn_common.records import ActionCommand, ActionStatus, EpisodeRequest
from socialdqn_common.runtime import BadInputLog, StartupError, declare, run_node, steady_timer
from socialdqn_msgs import msg as wire
from std_srvs.srv import Trigger

from pepper_bridge.core import BridgeCore

BACKENDS = ("sim", "naoqi")


class BridgeNode(Node):
    def __init__(self) -> None:
        super().__init__("pepper_bridge")
        backend = declare(self, "backend", "sim", f"robot backend: one of {BACKENDS}")
        timeout = declare(self, "action_timeout_s", 20.0, "wall seconds before an unfinished command is aborted")
        if not timeout > 0:  # 0 aborts every command at the first watchdog tick
            raise StartupError(f"pepper_bridge: action_timeout_s must be > 0, not {timeout}")
        reliable = QoSProfile(depth=100)
        self.status_pub = self.create_publisher(wire.ActionStatus, topics.ACTION_STATUS, reliable)
        self.core = BridgeCore(self.publish_status, lambda: self.get_clock().now().nanoseconds, timeout,
                               agents_on_graph=lambda: self.count_publishers(topics.EPISODE))
        self.bad_input = BadInputLog(self.get_logger())
        if backend == "sim":
            from pepper_bridge.backends.sim import SimBackend

            self.core.backend = SimBackend(self, self.core.on_backend_status)
        elif backend == "naoqi":
            from pepper_bridge.backends.naoqi import NaoqiBackend

            self.core.backend = NaoqiBackend(self, self.core.on_backend_status)
        else:
            raise StartupError(f"pepper_bridge: backend {backend!r} is not available; choose one of {BACKENDS}")
        self.create_subscription(wire.ActionCommand, topics.ACTION, self.on_action, reliable)
        self.create_subscription(wire.EpisodeRequest, topics.EPISODE, self.on_episode, reliable)
        steady_timer(self, 0.5, self.on_watchdog)
        self.create_service(Trigger, topics.EMERGENCY_STOP, self.on_emergency_stop)
        self.create_service(Trigger, topics.RESUME, self.on_resume)
        self.get_logger().info(f"bridge ready, backend {backend}")

    def publish_status(self, status: ActionStatus) -> None:
        self.status_pub.publish(to_message(status))

    def on_action(self, msg: wire.ActionCommand) -> None:
        action = parse_message(ActionCommand, msg, lambda error: self.bad_input("ignoring action", error))
        if action is not None:
            self.log_agent(self.core.on_action(action, time.monotonic_ns()))

    def on_episode(self, msg: wire.EpisodeRequest) -> None:
        request = parse_message(EpisodeRequest, msg,
                                lambda error: self.bad_input("ignoring episode request", error))
        if request is not None:
            self.log_agent(self.core.on_episode(request, time.monotonic_ns()))

    def log_agent(self, note: str | None) -> None:
        """The core's one line when another agent is refused or takes over."""
        if note:
            self.get_logger().warning(note)

    def on_watchdog(self) -> None:
        warning = self.core.check_timeout(time.monotonic_ns())
        if warning:
            self.get_logger().warning(warning)

    def on_emergency_stop(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        result = self.core.emergency_stop()
        response.success, response.message = result.stopped, result.detail
        self.get_logger().error(f"EMERGENCY STOP: {response.message}; commands refused until {topics.RESUME}")
        return response

    def on_resume(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.message = self.core.resume()
        response.success = True
        self.get_logger().warning(f"resume: {response.message}")
        return response

    def close(self) -> None:
        self.core.backend.close()


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
