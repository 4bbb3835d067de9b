"""hri_perception node: camera images in, per-frame face/emotion/gaze signals out (REP-155 names).

``detector: groundtruth`` (simulation) relays the sim_human node's ground truth for each image.
"""

from __future__ import annotations

import sys

from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Image
from socialdqn_msgs import topics
from socialdqn_msgs.records import FrameSignals, GroundTruth, RecordError, time_ns
from socialdqn_msgs.runtime import BadInputLog, StartupError, declare, run_node
from std_msgs.msg import String, UInt8

from hri_perception.expressions import UnknownExpression
from hri_perception.images import ImageError, image_to_gray
from hri_perception.relay import GroundTruthRelay

DETECTORS = ("groundtruth",)


class PerceptionNode(Node):
    def __init__(self) -> None:
        super().__init__("hri_perception")
        self.detector = declare(self, "detector", "groundtruth", f"one of {DETECTORS}")
        width = declare(self, "image_width", 320, "expected camera width (0 = any)")
        height = declare(self, "image_height", 240, "expected camera height (0 = any)")
        if self.detector not in DETECTORS:
            raise StartupError(f"hri_perception: detector {self.detector!r} is not available; choose {DETECTORS}")
        self.expect_size = (width, height) if width and height else None
        self.relay = GroundTruthRelay()
        reliable = QoSProfile(depth=50)
        self.signals_pub = self.create_publisher(String, topics.FRAME_SIGNALS, reliable)
        self.tracked_pub = self.create_publisher(String, topics.FACES_TRACKED, reliable)
        self.gazing_pub = self.create_publisher(String, topics.GAZING, reliable)
        self.face_pubs: dict[str, tuple] = {}
        # sensor-data QoS (best effort) matches both reliable and best-effort camera publishers
        self.create_subscription(Image, topics.CAMERA, self.on_image, qos_profile_sensor_data)
        self.create_subscription(String, topics.SIM_GROUND_TRUTH, self.on_truth, reliable)
        self.bad_input = BadInputLog(self.get_logger())

    def on_image(self, msg: Image) -> None:
        try:
            image_to_gray(msg, self.expect_size)
        except ImageError as error:
            self.bad_input("dropping camera image", error)
            return
        self._emit(self.relay.add_image(time_ns(msg.header.stamp)))

    def on_truth(self, msg: String) -> None:
        try:
            self._emit(self.relay.add_truth(GroundTruth.from_json(msg.data)))
        except (RecordError, UnknownExpression) as error:
            self.bad_input("dropping ground truth", error)

    def _emit(self, signals: FrameSignals | None) -> None:
        if signals is None:
            return
        self.signals_pub.publish(String(data=signals.to_json()))
        self.tracked_pub.publish(String(data=signals.face_id))
        if not signals.face_id:
            return
        expression_pub, engagement_pub = self._face_publishers(signals.face_id)
        expression_pub.publish(String(data=signals.expression))
        engagement_pub.publish(UInt8(data=signals.engagement))
        if signals.gazing:
            self.gazing_pub.publish(String(data=f"{signals.face_id}:"))  # empty receiver = the robot

    def _face_publishers(self, face_id: str) -> tuple:
        if face_id not in self.face_pubs:
            for old in list(self.face_pubs)[:-3]:  # ids change per person; keep a few
                for publisher in self.face_pubs.pop(old):
                    self.destroy_publisher(publisher)
            self.face_pubs[face_id] = (
                self.create_publisher(String, topics.face_topic(face_id, "expression"), 10),
                self.create_publisher(UInt8, topics.person_topic(face_id, "engagement_status"), 10),
            )
        return self.face_pubs[face_id]


def main(args: list[str] | None = None) -> int:
    return run_node(PerceptionNode, args)


if __name__ == "__main__":
    sys.exit(main())
