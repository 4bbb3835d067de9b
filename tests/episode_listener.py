"""Subscribes to the agent's episode requests with the agent's QoS and prints ``request <id>`` for each
(run as its own process by test_agent_node.py, which stops it with SIGSTOP: a reliable subscriber that
no longer acknowledges)."""

from __future__ import annotations

import sys

import rclpy
from ros_probe import spin_until_stopped
from socialdqn_common import qos, topics
from socialdqn_msgs import msg as wire


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("episode_listener")
    node.create_subscription(wire.EpisodeRequest, topics.EPISODE, lambda m: print("request", m.request, flush=True),
                             qos.agent_output())
    return spin_until_stopped(node)


if __name__ == "__main__":
    sys.exit(main())
