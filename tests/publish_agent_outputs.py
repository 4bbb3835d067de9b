"""Publishes a few agent outputs with the agent's QoS at once, then stays up keeping them for late
joiners (run as its own process by test_recorder_late.py); prints ``published`` when they are out."""

from __future__ import annotations

import sys

import rclpy
from bagfactory import step_record
from ros_probe import spin_until_stopped
from socialdqn_common import qos, topics
from socialdqn_common.messages import to_message
from socialdqn_common.records import ActionCommand, EpisodeRequest
from std_msgs.msg import Float32MultiArray

COUNT = 3


def outputs() -> dict[str, list]:
    """What is published on each agent output topic, in order."""
    return {
        topics.EPISODE: [to_message(EpisodeRequest(request=f"late:{k + 1}", episode=k + 1, agent="late"))
                         for k in range(COUNT)],
        topics.ACTION: [to_message(ActionCommand(id=f"late-{k + 1}", action="look", agent="late"))
                        for k in range(COUNT)],
        topics.Q_VALUES: [Float32MultiArray(data=[k, k + 0.25, k + 0.5, -k]) for k in range(COUNT)],
        topics.STEP: [to_message(step_record(1, k + 1, 12 * k), camera_topic=topics.CAMERA, action_index=3)
                      for k in range(COUNT)],
    }


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("agent_outputs")
    for topic, messages in outputs().items():
        publisher = node.create_publisher(type(messages[0]), topic, qos.agent_output())
        for message in messages:
            publisher.publish(message)
    print("published", flush=True)
    return spin_until_stopped(node)


if __name__ == "__main__":
    sys.exit(main())
