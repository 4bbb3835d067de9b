"""The simulated world run live, one tick at a time, with actions and resets arriving from outside.

This is the core of the sim_human node (no rclpy): it owns the monotonic simulated clock, runs
the same :class:`SocialEnv` world the in-process trainer uses, and reports each command's
lifecycle. What to publish is returned as plain data; the node only serialises it.
"""

from __future__ import annotations

import random
import uuid
from dataclasses import dataclass, field

import numpy as np
from socialdqn_common.records import ActionStatus, GroundTruth, RobotCommand

from sim_human.config import SimConfig
from sim_human.env import SocialEnv

NS = 1_000_000_000


@dataclass
class TickOutput:
    """What one tick produced: a camera frame (with its ground truth), statuses, a touch change."""

    stamp_ns: int
    frame: np.ndarray | None = None
    truth: GroundTruth | None = None
    statuses: list[ActionStatus] = field(default_factory=list)
    hand_touch: bool | None = None  # set when the touch state changed this tick


class LiveSim:
    def __init__(self, config: SimConfig, camera_rate_hz: float, seed: int = 0, start_ns: int = 0) -> None:
        if camera_rate_hz <= 0:
            raise ValueError("camera_rate_hz must be > 0")
        self.env = SocialEnv(config)
        self.rng = random.Random(seed)  # seeds each episode's world (see _reset_world)
        self.tick_ns = round(config.tick_s * NS)
        self.ticks_per_frame = max(1, round(1.0 / (camera_rate_hz * config.tick_s)))
        self.now_ns = start_ns
        self.ticks = 0
        self.command: RobotCommand | None = None
        self.started_ns = 0
        self.touching = False
        self.human_id = ""
        self._reset_world()

    def _reset_world(self) -> None:
        self.env.reset_world(self.rng.randrange(2**31))
        self.human_id = f"f{uuid.UUID(int=self.rng.getrandbits(128)).hex[:5]}"

    def handle(self, command: RobotCommand) -> list[ActionStatus]:
        """Accept a command: a reset preempts any action; an action while busy is rejected."""
        if command.command == "reset":
            statuses = []
            if self.command is not None:
                statuses.append(self._status(self.command, "aborted", detail="preempted by reset"))
                self.command = None
            self._reset_world()
            self.touching = False
            statuses.append(self._status(command, "started"))
            statuses.append(self._status(command, "finished"))
            return statuses
        if self.command is not None:
            return [self._status(command, "rejected", detail=f"busy with {self.command.command}")]
        self.command = command
        self.started_ns = self.now_ns
        self.env.start_action(command.command)
        return [self._status(command, "started")]

    def tick(self) -> TickOutput:
        self.env.tick()
        self.ticks += 1
        self.now_ns += self.tick_ns
        out = TickOutput(self.now_ns)
        if self.command is not None and self.env.action_done():
            hand_touch, eye_gaze = self.env.finish_action()
            out.statuses.append(self._status(self.command, "finished", hand_touch=hand_touch, eye_gaze=eye_gaze))
            self.command = None
        touching = bool(self.env.human.hand_touch) and self.command is not None
        if touching != self.touching:
            self.touching = touching
            out.hand_touch = touching
        if self.ticks % self.ticks_per_frame == 0:
            out.frame = self.env.render_frame()
            env = self.env
            out.truth = GroundTruth(
                stamp_ns=self.now_ns, face=env.face_label(), mutual_gaze=env.mutual_gaze(),
                engaged=bool(env.human.engaged), human_id=self.human_id, group=env.human.group,
                distance_m=round(float(env.human_distance()), 3), camera_style=env.config.camera_style,
                face_labels=env.config.face_labels)
        return out

    def _status(self, command: RobotCommand, state: str, **extra) -> ActionStatus:
        if state == "started" or command.command == "reset":
            started = self.now_ns
        else:  # a rejected command never started
            started = self.started_ns if state in ("finished", "aborted") else 0
        return ActionStatus(id=command.id, command=command.command, state=state, stamp_ns=self.now_ns,
                            started_ns=started, request=command.request, backend="sim", **extra)
