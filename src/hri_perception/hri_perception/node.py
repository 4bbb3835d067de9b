"""hri_perception node: camera images in, per-frame face/emotion/gaze signals out (REP-155 names).

``detector: groundtruth`` (simulation) relays the sim_human node's ground truth for each image;
``detector: haar_fer`` (the robot) computes them from the image alone (hri_perception.detector).
"""

from __future__ import annotations

import sys
import time

import cv2
from hri_msgs.msg import EngagementLevel, Expression, Gaze, IdsList
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Image, RegionOfInterest
from socialdqn_common import topics
from socialdqn_common.camera import DroppedFrames
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import FrameSignals, GroundTruth, NaoqiExpression, RecordError, time_ns
from socialdqn_common.runtime import BadInputLog, StartupError, declare, report_dropped_frames, run_node, steady_timer
from socialdqn_msgs import msg as wire
from std_msgs.msg import Bool

from hri_perception import rep155
from hri_perception.expressions import UnknownExpression
from hri_perception.images import ImageError, image_to_gray
from hri_perception.relay import GroundTruthRelay

DETECTORS = ("groundtruth", "haar_fer")


class PerceptionNode(Node):
    def __init__(self) -> None:
        super().__init__("hri_perception")
        self.detector = declare(self, "detector", "groundtruth", f"one of {DETECTORS}")
        width = declare(self, "image_width", 320, "expected camera width (0 = any)")
        height = declare(self, "image_height", 240, "expected camera height (0 = any)")
        drop_report = declare(self, "drop_report_s", 10.0, "wall seconds between reports of dropped camera frames")
        if self.detector not in DETECTORS:
            raise StartupError(f"hri_perception: detector {self.detector!r} is not available; choose {DETECTORS}")
        self.expect_size = (width, height) if width and height else None
        self.bad_input = BadInputLog(self.get_logger())
        reliable = QoSProfile(depth=50)
        self.signals_pub = self.create_publisher(wire.FrameSignals, topics.FRAME_SIGNALS, reliable)
        self.tracked_pub = self.create_publisher(IdsList, topics.FACES_TRACKED, reliable)
        self.gazing_pub = self.create_publisher(Gaze, topics.GAZING, reliable)
        self.camera_frame = ""  # the last image's frame_id, for the REP-155 headers
        self.face_pubs: dict[str, tuple] = {}
        self.relay = GroundTruthRelay()
        self.pipeline = None
        if self.detector == "haar_fer":
            self._start_haar_fer(reliable)
        else:
            self.create_subscription(wire.GroundTruth, topics.SIM_GROUND_TRUTH, self.on_truth, reliable)
        # sensor-data QoS (best effort) matches both reliable and best-effort camera publishers
        self.create_subscription(Image, topics.CAMERA, self.on_image, qos_profile_sensor_data)
        self.dropped = DroppedFrames()
        report_dropped_frames(self, self.dropped, drop_report)
        self.get_logger().info(f"perception ready, detector {self.detector}: {topics.CAMERA} in, "
                               f"{topics.FRAME_SIGNALS} and the REP-155 topics out")

    def _start_haar_fer(self, reliable: QoSProfile) -> None:
        from hri_perception.detector import EXPRESSION_SOURCES, GAZE_SOURCES, HaarFerDetector
        from hri_perception.faces import CascadeError, FaceDetector
        from hri_perception.fer_model import ExpressionClassifier, ModelUnavailable
        from hri_perception.tracker import FaceTracker

        expression_source = declare(self, "expression_source", "fer", f"haar_fer expressions: {EXPRESSION_SOURCES}")
        gaze_source = declare(self, "gaze_source", "frontal", f"haar_fer gaze: {GAZE_SOURCES}")
        max_age = declare(self, "naoqi_max_age_s", 1.0, "wall seconds a NAOqi expression/gaze stays usable")
        scale_factor = declare(self, "haar_scale_factor", 1.2, "Haar pyramid step (> 1; smaller = slower, finer)")
        min_neighbors = declare(self, "haar_min_neighbors", 5, "Haar detections needed to accept a face")
        min_size = declare(self, "haar_min_size", 30, "smallest face box in pixels (the cascade's window is 24)")
        track_iou = declare(self, "track_min_iou", 0.3, "overlap that keeps a face's id between frames")
        track_missing = declare(self, "track_max_missing", 3, "frames a face may be missed and keep its id")
        model_path = declare(self, "fer_model_path", "", "TFLite expression model ('' = the fer package's)")
        threads = declare(self, "cv_threads", 1, "OpenCV threads (1 leaves cores to the other nodes; 0 = auto)")
        self.camera_rate = declare(self, "camera_rate_hz", 10.0, "camera frame rate the pipeline must keep up with")
        stats_period = declare(self, "stats_period_s", 10.0, "seconds between processing-time reports (0 = off)")
        if threads > 0:
            cv2.setNumThreads(threads)
        try:
            faces = FaceDetector(scale_factor, min_neighbors, min_size)
            classifier = ExpressionClassifier(model_path or None, num_threads=1)
            tracker = FaceTracker(track_iou, track_missing)
            self.pipeline = HaarFerDetector(faces, classifier, tracker, expression_source, gaze_source, max_age)
        except (CascadeError, ModelUnavailable, ValueError) as error:
            raise StartupError(f"hri_perception cannot start haar_fer: {error}") from error
        if expression_source == "naoqi":
            self.create_subscription(wire.NaoqiExpression, topics.NAOQI_EXPRESSION, self.on_naoqi_expression, reliable)
        if gaze_source == "naoqi":
            self.create_subscription(Bool, topics.LOOKING_AT_ROBOT, self.on_looking, reliable)
        self.reported = (time.monotonic(), 0, 0, 0)  # when, frames, expression fallbacks, stale gazes
        if stats_period > 0:
            steady_timer(self, stats_period, self.report_stats)
        self.get_logger().info(f"haar_fer: expressions from {expression_source}, gaze from {gaze_source}, "
                               f"model {classifier.path}")

    def on_image(self, msg: Image) -> None:
        self.dropped.add(time_ns(msg.header.stamp))
        try:
            gray = image_to_gray(msg, self.expect_size)
        except ImageError as error:
            self.bad_input("dropping camera image", error)
            return
        self.camera_frame = msg.header.frame_id
        if self.pipeline is None:
            self._emit(self.relay.add_image(time_ns(msg.header.stamp)))
        else:
            self._emit(self.pipeline.process(gray, time_ns(msg.header.stamp)))

    def on_truth(self, msg: wire.GroundTruth) -> None:
        try:
            self._emit(self.relay.add_truth(from_message(GroundTruth, msg)))
        except (RecordError, UnknownExpression) as error:
            self.bad_input("dropping ground truth", error)

    def on_naoqi_expression(self, msg: wire.NaoqiExpression) -> None:
        try:
            self.pipeline.set_naoqi_expression(from_message(NaoqiExpression, msg))
        except RecordError as error:
            self.bad_input("dropping naoqi expression", error)

    def on_looking(self, msg: Bool) -> None:
        self.pipeline.set_looking_at_robot(msg.data)

    def report_stats(self) -> None:
        """Processing time and achieved rate over the frames since the last report."""
        now, stats, pipeline = time.monotonic(), self.pipeline.stats, self.pipeline
        then, count, fallbacks, stale = self.reported
        frames = stats.count - count
        fallbacks, stale = pipeline.expression_fallbacks - fallbacks, pipeline.gaze_stale - stale  # this period's
        self.reported = (now, stats.count, pipeline.expression_fallbacks, pipeline.gaze_stale)
        if frames == 0:
            self.get_logger().info(f"haar_fer: no camera frames in the last {now - then:.1f} s")
            return
        summary = stats.summary(last=frames)
        line = (f"haar_fer: {frames} frames in {now - then:.1f} s ({frames / (now - then):.1f} fps); processing "
                f"mean {summary.mean_ms:.1f} ms, p95 {summary.p95_ms:.1f} ms, max {summary.max_ms:.1f} ms")
        if fallbacks or stale:
            line += f"; naoqi expression missing/old {fallbacks} times (fer used), naoqi gaze missing/old {stale} times"
        period_ms = 1e3 / self.camera_rate if self.camera_rate > 0 else float("inf")
        if summary.mean_ms > period_ms:
            self.get_logger().warning(f"{line}: slower than the camera's {period_ms:.0f} ms period, frames are dropped")
        else:
            self.get_logger().info(line)

    def _emit(self, signals: FrameSignals | None) -> None:
        if signals is None:
            return
        frame = self.camera_frame
        message = to_message(signals)
        message.header.frame_id = frame
        self.signals_pub.publish(message)
        self.tracked_pub.publish(rep155.tracked_faces(signals, frame))
        if not signals.face_id:
            return
        publishers = self._face_publishers(signals.face_id)
        publishers[0].publish(rep155.expression(signals, frame))
        publishers[1].publish(rep155.engagement(signals, frame))
        if len(publishers) > 2 and signals.roi:
            x, y, w, h = signals.roi
            publishers[2].publish(RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h))
        if signals.gazing:
            self.gazing_pub.publish(rep155.gaze_at_robot(signals, frame))

    def _face_publishers(self, face_id: str) -> tuple:
        """expression, engagement_status and (haar_fer) roi publishers of one face id."""
        if face_id not in self.face_pubs:
            for old in list(self.face_pubs)[:-3]:  # ids change per person; keep a few
                for publisher in self.face_pubs.pop(old):
                    self.destroy_publisher(publisher)
            publishers = [
                self.create_publisher(Expression, topics.face_topic(face_id, "expression"), 10),
                self.create_publisher(EngagementLevel, topics.person_topic(face_id, "engagement_status"), 10),
            ]
            if self.pipeline is not None:
                publishers.append(self.create_publisher(RegionOfInterest, topics.face_topic(face_id, "roi"), 10))
            self.face_pubs[face_id] = tuple(publishers)
        return self.face_pubs[face_id]


def main(args: list[str] | None = None) -> int:
    return run_node(PerceptionNode, args)


if __name__ == "__main__":
    sys.exit(main())
