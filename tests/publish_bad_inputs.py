"""Publishes malformed messages into a running graph (run as its own process by test_graph.py)."""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from socialdqn_common import qos, topics
from std_msgs.msg import String


def image(encoding: str, width: int, height: int, size: int) -> Image:
    msg = Image(height=height, width=width, encoding=encoding, step=width)
    msg.header.stamp.sec = 1
    msg.data = bytes(size)
    return msg


# (type, topic, message, subscribers to wait for: the graph's nodes plus its two recorders)
BAD = [
    (Image, topics.CAMERA, image("yuv422", 320, 240, 320 * 240 * 2), 4),
    (Image, topics.CAMERA, image("mono8", 100, 100, 100 * 100), 4),
    (Image, topics.CAMERA, image("mono8", 320, 240, 1000), 4),
    (String, topics.FRAME_SIGNALS, String(data="not json"), 3),
    (String, topics.FRAME_SIGNALS, String(data='{"stamp_ns": 1, "face_id": "f1", "expression": "grumpy"}'), 3),
    (String, topics.SIM_GROUND_TRUTH, String(data='{"stamp_ns": "x"}'), 3),
    (String, topics.ACTION_STATUS, String(data='{"id": "z", "command": "fly", "state": "finished", "stamp_ns": 1}'),
     3),
    (String, topics.SIM_COMMAND, String(data="{}"), 1),
    (String, topics.ACTION, String(data="dance"), 3),
    (String, topics.ACTION, String(data=f'{{"id": "g-1", "action": "{"x" * 10_000}", "agent": "g"}}'), 3),
    (String, topics.EPISODE, String(data="[1, 2]"), 3),
]


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("bad_inputs")
    agent_topics = (topics.ACTION, topics.EPISODE)  # published as the agent does: the recorder expects its QoS
    publishers = [(node.create_publisher(kind, topic, qos.agent_output() if topic in agent_topics else
                                         QoSProfile(depth=10)), msg, n) for kind, topic, msg, n in BAD]
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and any(p.get_subscription_count() < n for p, _, n in publishers):
        rclpy.spin_once(node, timeout_sec=0.1)
    for _ in range(3):
        for publisher, msg, _ in publishers:
            publisher.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.2)
    time.sleep(0.5)  # let reliable deliveries drain before the publishers go away
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
