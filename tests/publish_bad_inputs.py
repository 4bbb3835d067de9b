"""Publishes malformed messages into a running graph (run as its own process by test_graph.py).

The typed messages cannot be malformed on the wire, so these are well-formed but invalid: what
the records' validation refuses (unknown names, empty ids, non-finite numbers, broken pairings).
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from socialdqn_common import qos, topics
from socialdqn_msgs import msg as wire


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
    (wire.FrameSignals, topics.FRAME_SIGNALS, wire.FrameSignals(face_id="f1", expression=""), 3),
    (wire.FrameSignals, topics.FRAME_SIGNALS, wire.FrameSignals(face_id="f1", expression="grumpy"), 3),
    (wire.GroundTruth, topics.SIM_GROUND_TRUTH, wire.GroundTruth(face="no_face", distance_m=math.nan), 3),
    (wire.ActionStatus, topics.ACTION_STATUS, wire.ActionStatus(id="z", command="fly", state="finished"), 3),
    (wire.RobotCommand, topics.SIM_COMMAND, wire.RobotCommand(), 1),
    (wire.ActionCommand, topics.ACTION, wire.ActionCommand(id="", action="wave", agent="g"), 3),
    (wire.ActionCommand, topics.ACTION, wire.ActionCommand(id="g-1", action="x" * 10_000, agent="g"), 3),
    (wire.EpisodeRequest, topics.EPISODE, wire.EpisodeRequest(request="", episode=1, agent="g"), 3),
]
CAMERA_REPEATS = 50  # 5 s of bad camera images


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
    # Camera subscribers take sensor-data QoS (best effort, the last 5 frames): under load the
    # simulator's frames push a bad one out before it is read, as on the robot. Keep offering them.
    cameras = [(publisher, msg) for publisher, msg, _ in publishers if publisher.topic_name == topics.CAMERA]
    for _ in range(CAMERA_REPEATS):
        for publisher, msg in cameras:
            publisher.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.1)
    time.sleep(0.5)  # let reliable deliveries drain before the publishers go away
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
