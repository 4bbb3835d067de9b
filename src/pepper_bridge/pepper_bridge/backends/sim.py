"""The ``sim`` backend: commands go to the sim_human node, its statuses come back to the bridge."""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile
from socialdqn_common import topics
from socialdqn_common.messages import parse_message, to_message
from socialdqn_common.records import ActionStatus, RobotCommand
from socialdqn_msgs import msg as wire

from pepper_bridge.core import StopResult


class SimBackend:
    name = "sim"

    def __init__(self, node: Node, report: Callable[[ActionStatus], None]) -> None:
        self.node = node
        self.report = report
        reliable = QoSProfile(depth=100)
        self.command_pub = node.create_publisher(wire.RobotCommand, topics.SIM_COMMAND, reliable)
        node.create_subscription(wire.ActionStatus, topics.SIM_STATUS, self.on_status, reliable)

    def execute(self, command: RobotCommand) -> None:
        self.command_pub.publish(to_message(command))

    def on_status(self, msg: wire.ActionStatus) -> None:
        status = parse_message(ActionStatus, msg,
                               lambda error: self.node.get_logger().error(f"ignoring simulator status: {error}"))
        if status is not None:
            self.report(status)

    def stop(self) -> StopResult:
        return StopResult(True, "the simulated robot has no motors; commands are refused until resume")

    def resume(self) -> None:
        """Nothing to reopen: the core's refusal is the whole stop of a simulated robot."""

    def close(self) -> None:
        pass
