"""Subscribes to the agent's episode requests with the agent's QoS and prints ``request <id>`` for each
(run as its own process by test_agent_node.py, which stops it with SIGSTOP: a reliable subscriber that
no longer acknowledges)."""

from __future__ import annotations

import contextlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from socialdqn_common import qos, topics
from socialdqn_msgs import msg as wire


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("episode_listener")
    node.create_subscription(wire.EpisodeRequest, topics.EPISODE, lambda m: print("request", m.request, flush=True),
                             qos.agent_output())
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        rclpy.spin(node)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
