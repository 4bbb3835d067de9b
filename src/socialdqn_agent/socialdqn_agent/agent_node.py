"""socialdqn_agent node: camera frames and face signals in, one social action per step out.

A thin shell around :class:`socialdqn_agent.agent_loop.AgentLoop`: it loads the checkpoint,
converts messages, and publishes what the loop decides. Runs with ``use_sim_time`` in simulation;
its watchdogs use the wall clock so they fire even when the simulator stops.
"""

from __future__ import annotations

import math
import sys
import time
import uuid
from dataclasses import dataclass

import torch
from hri_perception.images import ImageError, image_to_gray
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from socialdqn_common import qos, topics
from socialdqn_common.camera import DroppedFrames
from socialdqn_common.emotions import CLASS_NAMES
from socialdqn_common.messages import parse_message, to_message
from socialdqn_common.records import (
    SOCIAL_ACTIONS,
    ActionCommand,
    ActionStatus,
    EpisodeRequest,
    FrameSignals,
    StepRecord,
    time_ns,
)
from socialdqn_common.reward import RewardTable
from socialdqn_common.runtime import (
    BadInputLog,
    StartupError,
    declare,
    leveled_log,
    report_dropped_frames,
    run_node,
    steady_timer,
)
from socialdqn_common.state import FRAME_INTERVAL_S
from socialdqn_msgs import msg as wire
from std_msgs.msg import Float32MultiArray

from socialdqn_agent.agent_loop import AgentLoop, Callbacks, LoopConfig
from socialdqn_agent.checkpoint import CheckpointError, load_checkpoint, network_from_checkpoint, recorded_config
from socialdqn_agent.face_labels import LearnedFrom, face_label_note, learned_from
from socialdqn_agent.learner import default_device
from socialdqn_agent.network import build_network
from socialdqn_agent.policy import Decision, EpsilonSchedule, Policy
from socialdqn_agent.presets import ConfigError, load_new_config

# How long a stopping agent waits, at most, for its reliable subscribers (the recorder) to acknowledge its
# last outputs. Fast DDS (Jazzy's default middleware) readers acknowledge a few samples only when the
# writer's periodic heartbeat asks, every 3 s by default: measured, a live subscriber's acknowledgement came
# up to 3.01 s after the message, so a shorter wait warned about subscribers that had the message; 1 s more
# for a loaded machine.
SHUTDOWN_ACK_S = 4.0


@dataclass(frozen=True)
class ActingConfig:
    """What acting needs of a run's config, read from the checkpoint's (or a preset's) mapping without
    the simulator's config classes, so a robot install needs no ``sim_human``."""

    social: bool
    num_emotion_classes: int
    max_steps: int
    rewards: RewardTable
    frame_interval_s: float  # the spacing of the frames the network learned from
    # where its face labels came from: the simulator's rule, then bags (socialdqn_agent.face_labels)
    learned_from: LearnedFrom

    @classmethod
    def from_mapping(cls, config: dict) -> ActingConfig:
        try:
            env = config["env"]
            acting = cls(social=config["social"], num_emotion_classes=env["num_emotion_classes"],
                         max_steps=env["max_steps"], rewards=RewardTable.from_dict(config.get("rewards")),
                         # configs that do not name it come from runs that all captured SimDRLSR's spacing
                         frame_interval_s=float(env.get("frame_interval_s", FRAME_INTERVAL_S)),
                         learned_from=learned_from(config))
        except (KeyError, TypeError, ValueError) as error:
            raise ConfigError(f"the run's config cannot drive the agent: {error!r}") from error
        if not isinstance(acting.social, bool) or acting.num_emotion_classes not in CLASS_NAMES \
                or not isinstance(acting.max_steps, int) or acting.max_steps < 1 \
                or not math.isfinite(acting.frame_interval_s) or acting.frame_interval_s <= 0:
            raise ConfigError(f"the run's config cannot drive the agent: social {acting.social!r}, "
                              f"{acting.num_emotion_classes!r} emotion classes, max_steps {acting.max_steps!r}, "
                              f"frame_interval_s {acting.frame_interval_s!r}")
        return acting


def acting_interval(requested_s: float, trained_s: float) -> tuple[float, str]:
    """The frame spacing to act on, and a warning when it is not the one the network learned from
    (``requested_s`` 0: the trained one). Another spacing is allowed, e.g. to rehearse faster, but it
    builds states the network never saw, so it is said at startup rather than left silent."""
    if requested_s < 0:
        raise ValueError(f"frame_interval_s must be >= 0 (0: the checkpoint's), not {requested_s}")
    if requested_s == 0 or math.isclose(requested_s, trained_s):
        return trained_s, ""
    return requested_s, (f"frame_interval_s {requested_s:g} s, but the network learned from frames "
                         f"{trained_s:g} s apart: its states will not look like its training states")


def load_policy_and_config(checkpoint: str, preset: str, schedule: EpsilonSchedule, seed: int, device: str
                           ) -> tuple[Policy, ActingConfig, str]:
    """The acting network and the config it was trained with; without a checkpoint an untrained net."""
    if checkpoint:
        data = load_checkpoint(checkpoint, device)
        config = ActingConfig.from_mapping(recorded_config(data, f"checkpoint {checkpoint}"))
        network, _ = network_from_checkpoint(data, device, expect_emotions=config.num_emotion_classes)
        source = f"checkpoint {checkpoint}"
    else:
        config = ActingConfig.from_mapping(load_new_config(preset))
        torch.manual_seed(seed)
        network = build_network(config.social, config.num_emotion_classes)
        source = f"an UNTRAINED network (no checkpoint; preset {preset})"
    return Policy(network, schedule, seed, device), config, source


class AgentNode(Node):
    def __init__(self) -> None:
        super().__init__("socialdqn_agent")
        checkpoint = declare(self, "checkpoint", "", "checkpoint file or run folder ('' = untrained network)")
        preset = declare(self, "preset", "fast", "config preset used when no checkpoint is given")
        epsilon = declare(self, "epsilon", 0.0, "exploration rate at the start (0 = greedy)")
        epsilon_end = declare(self, "epsilon_end", -1.0, "exploration rate at the end (-1 = same as epsilon)")
        decay = declare(self, "epsilon_decay_steps", 0, "decisions over which epsilon moves linearly to epsilon_end")
        requested_interval = declare(self, "frame_interval_s", 0.0,
                                     "seconds (ROS time of the frame stamps) between frames; 0 = the checkpoint's")
        stale = declare(self, "stale_timeout_s", 3.0, "wall seconds without input before waiting instead")
        action_timeout = declare(self, "action_timeout_s", 20.0, "wall seconds to wait for an action to finish")
        reset_timeout = declare(self, "reset_timeout_s", 5.0, "wall seconds to wait for a reset, then retry")
        max_steps = declare(self, "max_steps", 0, "steps per episode (0 = the checkpoint's config)")
        seed = declare(self, "seed", 0, "seed of the exploration draws")
        device = declare(self, "device", "auto", "auto | cpu | cuda[:N]")
        width = declare(self, "image_width", 320, "expected camera width (0 = any)")
        height = declare(self, "image_height", 240, "expected camera height (0 = any)")
        threads = declare(self, "torch_threads", 1, "CPU threads for the network (1 leaves cores to the other nodes)")
        camera_qos = declare(self, "camera_reliability", "best_effort",
                             "best_effort accepts reliable and best-effort cameras")
        drop_report = declare(self, "drop_report_s", 10.0, "wall seconds between reports of dropped camera frames")
        torch.set_num_threads(max(1, threads))
        try:
            schedule = EpsilonSchedule(epsilon, epsilon if epsilon_end < 0 else epsilon_end, decay)
            device = str(default_device()) if device == "auto" else device
            policy, config, source = load_policy_and_config(checkpoint, preset, schedule, seed, device)
            interval, interval_warning = acting_interval(requested_interval, config.frame_interval_s)
            loop_config = LoopConfig(frame_interval_s=interval, max_steps=max_steps or config.max_steps,
                                     num_emotion_classes=config.num_emotion_classes, stale_timeout_s=stale,
                                     action_timeout_s=action_timeout, reset_timeout_s=reset_timeout)
        except (CheckpointError, ConfigError, ValueError) as error:
            raise StartupError(f"socialdqn_agent cannot start: {error}") from error
        self.expect_size = (width, height) if width and height else None
        face_note = ""
        if checkpoint:  # an untrained network learned from no labels
            face_note = face_label_note(config.learned_from, self.expect_size)
        # all transient local: a recorder that starts with the agent, or joins later, still gets the first ones
        self.action_pub = self.create_publisher(wire.ActionCommand, topics.ACTION, qos.agent_output())
        self.q_pub = self.create_publisher(Float32MultiArray, topics.Q_VALUES, qos.agent_output())
        self.step_pub = self.create_publisher(wire.Transition, topics.STEP, qos.agent_output())
        self.episode_pub = self.create_publisher(wire.EpisodeRequest, topics.EPISODE, qos.agent_output())
        self.loop = AgentLoop(loop_config, policy, config.rewards,
                              Callbacks(self.publish_action, self.publish_episode, self.publish_step,
                                        leveled_log(self.get_logger())),
                              token=f"a{uuid.uuid4().hex[:6]}")
        image_qos = QoSProfile(depth=20)
        image_qos.reliability = (ReliabilityPolicy.RELIABLE if camera_qos == "reliable"
                                 else ReliabilityPolicy.BEST_EFFORT)
        self.camera_sub = self.create_subscription(Image, topics.CAMERA, self.on_image, image_qos)
        self.create_subscription(wire.FrameSignals, topics.FRAME_SIGNALS, self.on_signals, QoSProfile(depth=1000))
        self.create_subscription(wire.ActionStatus, topics.ACTION_STATUS, self.on_status, QoSProfile(depth=100))
        self.started = False
        self.bad_input = BadInputLog(self.get_logger())
        self.dropped = DroppedFrames()
        report_dropped_frames(self, self.dropped, drop_report)
        steady_timer(self, 0.05, self.on_watchdog)
        self.get_logger().info(
            f"agent {self.loop.token} acting with {source}: {type(policy.network).__name__}, "
            f"{config.num_emotion_classes} emotion classes, max {loop_config.max_steps} steps, "
            f"epsilon {schedule.start:g}->{schedule.end:g} over {schedule.decay_steps} decisions, "
            f"frames every {interval:g} s")
        for warning in (interval_warning, face_note):
            if warning:
                self.get_logger().warning(warning)

    def close(self) -> None:
        """Before the publishers are destroyed, wait for the last outputs to be acknowledged: a reliable
        message that did not arrive is resent only while its writer exists, so a Ctrl-C right after a
        decision could leave the bag an action without its Q-values. Returns at once when every output
        is acknowledged already (no output in the last few seconds)."""
        if not self.context.ok():  # shut down from outside: the publishers can no longer be asked
            return
        publishers = (self.action_pub, self.q_pub, self.step_pub, self.episode_pub)
        if all(publisher.wait_for_all_acked(Duration(seconds=0)) for publisher in publishers):
            return
        self.get_logger().info(f"waiting up to {SHUTDOWN_ACK_S:g} s for subscribers to acknowledge the last outputs")
        deadline = time.monotonic() + SHUTDOWN_ACK_S
        for publisher in publishers:
            if not publisher.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic()))):
                self.get_logger().warning(f"stopping before every subscriber of {publisher.topic_name} "
                                          f"acknowledged its last messages (waited up to {SHUTDOWN_ACK_S:g} s)")

    # --- outputs ---
    def publish_action(self, command: ActionCommand, decision: Decision) -> None:
        self.action_pub.publish(to_message(command))
        self.q_pub.publish(Float32MultiArray(data=[float(q) for q in decision.q_values]))

    def publish_episode(self, request: EpisodeRequest) -> None:
        self.episode_pub.publish(to_message(request))

    def publish_step(self, record: StepRecord) -> None:
        # the bag's Transition: the camera topic (as remapped) its states' stamps refer to, the action's index
        self.step_pub.publish(to_message(record, camera_topic=self.camera_sub.topic_name,
                                         action_index=SOCIAL_ACTIONS.index(record.action)))
        end = " (episode end)" if record.terminated or record.truncated else ""
        self.get_logger().info(f"episode {record.episode} step {record.step}: {record.action} "
                               f"reward {record.reward:+.2f}{end}")

    # --- inputs ---
    def on_image(self, msg: Image) -> None:
        stamp = time_ns(msg.header.stamp)
        self.dropped.add(stamp)
        try:
            gray = image_to_gray(msg, self.expect_size)
        except ImageError as error:
            self.bad_input("dropping camera image", error)
            return
        self.loop.add_frame(stamp, gray, time.monotonic())

    def on_signals(self, msg: wire.FrameSignals) -> None:
        signals = parse_message(FrameSignals, msg, lambda error: self.bad_input("dropping frame signals", error))
        if signals is None:
            return
        error = self.loop.on_signals(signals, time.monotonic())
        if error:
            self.bad_input("frame signals", f"{error}; the frame's label is ignored")

    def on_status(self, msg: wire.ActionStatus) -> None:
        status = parse_message(ActionStatus, msg, lambda error: self.bad_input("dropping action status", error))
        if status is not None:
            self.loop.on_status(status, time.monotonic())

    def on_watchdog(self) -> None:
        wall = time.monotonic()
        if not self.started:
            if self.count_publishers(topics.ACTION_STATUS) > 0:  # a bridge is there: begin
                self.started = True
                self.loop.start(wall)
            return
        self.loop.watchdog(wall)


def main(args: list[str] | None = None) -> int:
    return run_node(AgentNode, args)


if __name__ == "__main__":
    sys.exit(main())
