"""Experience recorder node: every contract topic, byte for byte, plus one Transition per step.

Subscribes with KEEP_ALL so nothing is dropped silently, and to the agent's outputs transient-local
so what the agent published before this recorder was discovered still arrives; writes the serialised
messages as they arrive (no re-encoding), each topic with the QoS its publishers offered (as
``ros2 bag record`` does, so ``ros2 bag play`` offers it again); turns each agent step record into a
``socialdqn_msgs/msg/Transition``, and flushes the bag every ``flush_every_s`` so a SIGKILL loses at
most that much.
Ctrl-C or SIGTERM closes the bag (metadata.yaml written).
"""

from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from socialdqn_common import qos, topics
from socialdqn_common.camera import DroppedFrames
from socialdqn_common.messages import parse_message
from socialdqn_common.records import StepRecord
from socialdqn_common.runtime import StartupError, declare, report_dropped_frames, run_node, steady_timer
from socialdqn_msgs.msg import Transition

from socialdqn_data.bag import (
    RECORDED_TOPICS,
    TRANSITION_TYPE,
    BagError,
    BagWriter,
    cdr_stamp_ns,
    message_definition,
    offered_qos,
    ros_message_class,
)

IMAGE_TYPE = "sensor_msgs/msg/Image"
CDR_HEADER = 4  # bytes of encapsulation header every serialised message starts with


def default_bag_name() -> str:
    return time.strftime("socialdqn_%Y%m%d_%H%M%S")


class RecorderNode(Node):
    DRAIN_ON_STOP_S = 0.5  # run_node: what reached the recorder before Ctrl-C is written, not dropped

    def __init__(self) -> None:
        super().__init__("socialdqn_recorder")
        output_dir = declare(self, "output_dir", "bags", "folder that receives one bag folder per recording")
        name = declare(self, "bag_name", "", "bag folder name ('' = socialdqn_<date>_<time>)")
        compression = declare(self, "compression", "zstd", "zstd (MCAP chunk compression) or none")
        flush_every = declare(self, "flush_every_s", 1.0, "wall seconds between flushes to disk")
        if flush_every <= 0:
            raise StartupError(f"recorder: flush_every_s must be > 0, not {flush_every}")
        extra = declare(self, "extra_topics", [""], "more topics as topic=pkg/msg/Type")
        drop_report = declare(self, "drop_report_s", 10.0, "wall seconds between reports of dropped camera frames")
        self.path = Path(output_dir) / (name or default_bag_name())
        wanted = dict(RECORDED_TOPICS)
        for item in extra:
            if item:
                topic, _, msgtype = item.partition("=")
                wanted[topic] = msgtype
        try:
            classes = {topic: ros_message_class(msgtype) for topic, msgtype in wanted.items()}
            for msgtype in {*wanted.values(), TRANSITION_TYPE}:
                message_definition(msgtype)  # a type the bag cannot describe fails here, not at its first message
            self.bag = BagWriter(self.path, compression)
        except (BagError, ImportError, AttributeError, ValueError) as error:
            raise StartupError(f"recorder cannot start: {error}") from error
        reliable = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        self.classes, self.image_subs = classes, {}
        for topic, msgtype in wanted.items():
            if msgtype == IMAGE_TYPE:  # best effort until the publishers are known (see match_image_qos)
                self._subscribe_image(topic, ReliabilityPolicy.BEST_EFFORT)
                continue
            # everything else must arrive; the agent's outputs published before this recorder was
            # discovered are delivered late (transient local)
            profile = qos.agent_output_recording() if topic in qos.AGENT_OUTPUTS else reliable
            self.create_subscription(classes[topic], topic, self._writer_for(topic, msgtype), profile, raw=True)
        self.last_step: dict[tuple[str, int], int] = {}
        self.transitions = 0
        self.gaps = 0
        self.invalid = 0
        steady_timer(self, flush_every, self.bag.flush)
        steady_timer(self, 1.0, self.match_image_qos)
        self.dropped = DroppedFrames()  # of the contract's camera; extra image topics are recorded, not counted
        report_dropped_frames(self, self.dropped, drop_report)
        self.get_logger().info(f"recording {len(wanted)} topics to {self.path}")

    def _subscribe_image(self, topic: str, reliability: ReliabilityPolicy) -> None:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=reliability)
        self.image_subs[topic] = (reliability, self.create_subscription(
            self.classes[topic], topic, self._writer_for(topic, IMAGE_TYPE), qos, raw=True))

    def match_image_qos(self) -> None:
        """Reliable while every camera publisher is, best effort as soon as one is not.

        A best-effort subscription accepts both kinds of publisher but drops images under load;
        as ``ros2 bag record`` does, the recorder adapts to what the publishers offer.
        """
        for topic, (current, subscription) in list(self.image_subs.items()):
            offered = [info.qos_profile.reliability for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue
            wanted = (ReliabilityPolicy.RELIABLE if all(r == ReliabilityPolicy.RELIABLE for r in offered)
                      else ReliabilityPolicy.BEST_EFFORT)
            if wanted != current:
                self.destroy_subscription(subscription)
                self._subscribe_image(topic, wanted)
                self.get_logger().info(f"{topic}: recording with {wanted.name.lower()} QoS to match its publishers")

    def _writer_for(self, topic: str, msgtype: str):
        def write(data: bytes) -> None:
            if len(data) < CDR_HEADER:  # seen once from a subscription replaced in the same spin: no message
                self.invalid += 1
                return
            if topic not in self.bag.topics:  # what its publishers offered, as ros2 bag record keeps it
                self.bag.add_topic(topic, msgtype, [offered_qos(info.qos_profile)
                                                    for info in self.get_publishers_info_by_topic(topic)])
            self.bag.write_raw(topic, msgtype, self.get_clock().now().nanoseconds, data)
            if topic == topics.CAMERA:
                with contextlib.suppress(BagError):  # an encapsulation we cannot read is still recorded
                    self.dropped.add(cdr_stamp_ns(data))
            elif topic == topics.STEP:
                self.on_step(data)

        return write

    def on_step(self, data: bytes) -> None:
        """A valid step from the agent (already a Transition) goes to the transitions topic as it came."""
        def refuse(error: object) -> None:
            self.get_logger().error(f"step record not recorded as a transition: {error}")

        try:
            message = deserialize_message(data, Transition)
        except Exception as error:  # noqa: BLE001 - rclpy raises several kinds for undecodable bytes
            self.gaps += 1
            refuse(error)
            return
        record = parse_message(StepRecord, message, refuse)
        if record is None:
            return
        episode = (record.run, record.episode)
        expected = self.last_step.get(episode, 0) + 1
        if record.step != expected:
            self.gaps += 1
            self.get_logger().warning(f"transition gap: episode {record.episode} step {record.step} "
                                      f"arrived after step {expected - 1}")
        self.last_step[episode] = record.step
        self.bag.write_raw(topics.TRANSITIONS, TRANSITION_TYPE, self.get_clock().now().nanoseconds, data)
        self.transitions += 1

    def close(self) -> None:
        self.bag.close()
        total = sum(self.bag.counts.values())
        print(f"[recorder] closed {self.path}: {total} messages, {self.transitions} transitions, "
              f"{self.gaps} gaps, {self.invalid} empty deliveries skipped, {self.dropped.dropped} camera frames "
              f"never received", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
