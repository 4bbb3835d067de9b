"""sim_human node: the simulated human and robot body, live on ROS 2 in (accelerated) simulated time.

Publishes ``/clock``, the robot camera, the ground truth of every frame and the hand-touch event;
executes the commands the pepper_bridge sim backend sends and reports their lifecycle.
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image
from socialdqn_common import topics
from socialdqn_common.camera import FRAME_ID, NAOQI_RESOLUTIONS
from socialdqn_common.emotions import FACE_LABELS
from socialdqn_common.messages import parse_message, to_message
from socialdqn_common.records import ActionStatus, RobotCommand, split_ns
from socialdqn_common.runtime import StartupError, declare, run_node
from socialdqn_msgs import msg as wire
from std_msgs.msg import Bool

from sim_human.camera import IMAGE_ENCODINGS, image_fields
from sim_human.config import IDLE_ACTION_RULES, ROBOT_PLACEMENT_MODES, SimConfig
from sim_human.live import LiveSim
from sim_human.styles import RANDOMIZED, STYLES
from sim_human.tables import EMOTION_GROUPS

ENCODINGS = tuple(IMAGE_ENCODINGS)
MAX_TICKS_PER_CALLBACK = 50


class SimHumanNode(Node):
    def __init__(self) -> None:
        super().__init__("sim_human")
        self.rate = declare(self, "rate", 1.0, "simulated seconds per wall second (1 = real time)")
        camera_rate = declare(self, "camera_rate_hz", 10.0, "camera frames per simulated second")
        self.encoding = declare(self, "encoding", "mono8", "camera encoding: mono8 or rgb8 (naoqi_driver2)")
        camera_qos = declare(self, "camera_reliability", "reliable", "camera QoS: reliable or best_effort")
        seed = declare(self, "seed", 0, "random seed of the simulated humans")
        override = declare(self, "emotion_override", "", f"force every human's group: {EMOTION_GROUPS} or ''")
        alternate = declare(self, "alternate_neutral_hsclose", False, "use the alternate Neutral HSClose row")
        style = declare(self, "camera_style", RANDOMIZED, f"how the camera draws the world: one of {STYLES}")
        resolution = declare(self, "resolution", "qvga",
                             f"camera mode as Pepper's top camera: one of {tuple(NAOQI_RESOLUTIONS)}")
        world = SimConfig()  # the calibrated world by default; the old one: room_scale 1.0, idle_action_rule robot_last
        room_scale = declare(self, "room_scale", world.room_scale, "the hall's size (docs/simulator.md)")
        idle_rule = declare(self, "idle_action_rule", world.idle_action_rule,
                            f"what the human perceives between robot actions: one of {IDLE_ACTION_RULES}")
        placement = declare(self, "robot_placement", world.robot_placement,
                            f"where the robot stands each episode: one of {ROBOT_PLACEMENT_MODES}")
        face_labels = declare(self, "face_labels", world.face_labels,
                              f"which faces the ground truth labels: one of {FACE_LABELS} (recall: as the "
                              f"robot's detector finds them in this node's camera mode)")
        if self.rate <= 0:
            raise StartupError(f"sim_human: rate must be > 0, not {self.rate}")
        if self.encoding not in ENCODINGS:
            raise StartupError(f"sim_human: encoding must be one of {ENCODINGS}, not {self.encoding!r}")
        if resolution not in NAOQI_RESOLUTIONS:
            raise StartupError(f"sim_human: resolution must be one of {tuple(NAOQI_RESOLUTIONS)}, not {resolution!r}")
        _, width, height = NAOQI_RESOLUTIONS[resolution]
        if camera_qos not in ("reliable", "best_effort"):
            raise StartupError(f"sim_human: camera_reliability must be reliable or best_effort, not {camera_qos!r}")
        try:
            config = SimConfig.from_dict({"emotion_override": override or None,
                                          "alternate_neutral_hsclose": alternate, "camera_style": style,
                                          "room_scale": room_scale, "idle_action_rule": idle_rule,
                                          "robot_placement": placement, "camera_width": width,
                                          "camera_height": height, "face_labels": face_labels,
                                          "face_recall_camera": resolution})
            self.sim = LiveSim(config, camera_rate, seed=seed, start_ns=time.time_ns())
        except (TypeError, ValueError) as error:
            raise StartupError(f"sim_human: {error}") from error
        # deeper than naoqi_driver2's 10: at rate 20 and 10 Hz a depth of 100 is 0.5 s of frames that a briefly
        # busy reliable subscriber (the recorder) can still catch up on
        image_qos = QoSProfile(depth=100) if camera_qos == "reliable" else qos_profile_sensor_data
        if camera_qos == "reliable":
            image_qos.reliability = ReliabilityPolicy.RELIABLE
        reliable = QoSProfile(depth=1000)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, 10)
        self.image_pub = self.create_publisher(Image, topics.CAMERA, image_qos)
        self.truth_pub = self.create_publisher(wire.GroundTruth, topics.SIM_GROUND_TRUTH, reliable)
        self.status_pub = self.create_publisher(wire.ActionStatus, topics.SIM_STATUS, reliable)
        self.touch_pub = self.create_publisher(Bool, topics.HAND_TOUCH, reliable)
        self.create_subscription(wire.RobotCommand, topics.SIM_COMMAND, self.on_command, reliable)
        self.tick_s = config.tick_s
        self._wall0 = time.perf_counter()
        self._ticks_done = 0
        self.create_timer(max(self.tick_s / self.rate, 0.002), self.on_timer)
        self.get_logger().info(f"simulating at {self.rate:g}x real time, camera {camera_rate:g} Hz {width}x{height} "
                               f"{self.encoding}, "
                               f"{style} style, room_scale {config.room_scale:g}, idle_action_rule "
                               f"{config.idle_action_rule}, robot_placement {config.robot_placement}, "
                               f"face_labels {config.face_labels}"
                               + (f" ({config.face_recall_camera})" if config.face_labels == "recall" else ""))

    def on_command(self, msg: wire.RobotCommand) -> None:
        command = parse_message(RobotCommand, msg,
                                lambda error: self.get_logger().error(f"ignoring robot command: {error}"))
        if command is not None:
            self._publish_statuses(self.sim.handle(command))

    def on_timer(self) -> None:
        due = int((time.perf_counter() - self._wall0) * self.rate / self.tick_s) - self._ticks_done
        if due > MAX_TICKS_PER_CALLBACK:  # fell behind: slow the simulated clock rather than burst
            self._ticks_done += due - MAX_TICKS_PER_CALLBACK
            due = MAX_TICKS_PER_CALLBACK
        for _ in range(due):
            self._ticks_done += 1
            out = self.sim.tick()
            sec, nanosec = split_ns(out.stamp_ns)
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = sec, nanosec
            self.clock_pub.publish(clock)
            if out.frame is not None:
                image = Image(**image_fields(out.frame, self.encoding))
                image.header.stamp = clock.clock
                image.header.frame_id = FRAME_ID
                truth = to_message(out.truth)
                truth.header.frame_id = FRAME_ID
                self.truth_pub.publish(truth)
                self.image_pub.publish(image)
            if out.hand_touch is not None:
                self.touch_pub.publish(Bool(data=out.hand_touch))
            self._publish_statuses(out.statuses)

    def _publish_statuses(self, statuses: list[ActionStatus]) -> None:
        for status in statuses:
            self.status_pub.publish(to_message(status))


def main(args: list[str] | None = None) -> int:
    return run_node(SimHumanNode, args)


if __name__ == "__main__":
    sys.exit(main())
