"""SocialEnv: the SimDRLSR interaction loop as a gymnasium environment, in simulated time.

One step = the robot action (>= 3 s, a touched handshake runs on through its closing motion), its
reward from the events of that window, then 8 frames captured 1 s apart while the robot idles.
An episode ends on a successful handshake (terminated) or after ``max_steps`` steps (truncated).
"""

from __future__ import annotations

import math
import random
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from socialdqn_common.actions import ACTIONS
from socialdqn_common.emotions import GROUP_TO_EKMAN, NO_FACE, majority_class, one_hot, override_group
from socialdqn_common.reward import RewardTable, step_outcome
from socialdqn_common.state import to_network_frame

from sim_human.camera import HEAD_RADIUS_M, Camera
from sim_human.config import SimConfig
from sim_human.face_recall import face_height_qvga_px, face_view, shipped_curve
from sim_human.human import SimHuman
from sim_human.robot import SimRobot
from sim_human.styles import Scene, make_renderer
from sim_human.tables import EMOTION_GROUPS, ReactionTables
from sim_human.world import ROBOT_YAW_JITTER, bearing_to, distance, wrap_angle


class SocialEnv(gym.Env):
    """Observation: ``{"frames": uint8 (8, 198, 198), "emotion": float32 one-hot}``; 4 discrete actions."""

    metadata = {"render_modes": []}

    def __init__(self, config: SimConfig | None = None, rewards: RewardTable | None = None) -> None:
        self.config = config or SimConfig()
        self.rewards = rewards or RewardTable()
        self.tables = ReactionTables.load(self.config.alternate_neutral_hsclose)
        self.rng = random.Random()
        self.robot = SimRobot(self.config, self.rng)
        self.human = SimHuman(self.config, self.tables, self.rng)
        self.camera = Camera(self.config)  # the frustum face labels use, whatever the style
        self.renderer = make_renderer(self.config, self.camera)
        recall = self.config.face_labels == "recall"
        self.face_recall = shipped_curve(self.config.face_recall_camera) if recall else None
        self.label_rng = random.Random()  # face_labels "recall" draws here: the world's draws stay as they are
        size, frames = self.config.frame_size, self.config.frames_per_state
        self.observation_space = spaces.Dict(
            {
                "frames": spaces.Box(0, 255, (frames, size, size), np.uint8),
                "emotion": spaces.Box(0.0, 1.0, (self.config.num_emotion_classes,), np.float32),
            }
        )
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.now = 0.0
        self.steps = 0
        self.frame_labels: list[str] = []
        self._ticks_per_frame = max(1, round(self.config.frame_interval_s / self.config.tick_s))
        self._eye_gaze = False

    # --- gymnasium API ---
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.reset_world(seed)
        obs = self._capture()
        return obs, self._info(action=None, hand_touch=False, eye_gaze=False, reward=0.0, penalty=0.0)

    def step(self, action: int):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {len(ACTIONS)}), not {action!r}")
        name = ACTIONS[int(action)]
        self.start_action(name)
        while not self.action_done():
            self.tick()
        hand_touch, eye_gaze = self.finish_action()
        self.steps += 1
        outcome = step_outcome(self.rewards, name, hand_touch, eye_gaze, self.steps, self.config.max_steps)
        obs = self._capture()
        info = self._info(name, hand_touch, eye_gaze, outcome.action_reward, outcome.timeout_penalty)
        return obs, outcome.reward, outcome.terminated, outcome.truncated, info

    # --- the world, one tick at a time (also driven live by the sim_human node) ---
    def reset_world(self, seed: int | None = None) -> None:
        """A new human (random group unless overridden) at a random spawn point; the robot at rest."""
        if seed is not None:
            self.rng.seed(seed)
            self.renderer.seed(seed)
        # from the world's state, so a run resumed from env.rng's saved state draws the same labels
        self.label_rng.seed(repr(self.rng.getstate()))
        if self.config.robot_placement == "random":  # the fixed placement draws nothing: its streams stay as they were
            x, y, yaw = self.rng.choice(self.human.room.robot_placements)
            self.robot.place((x, y), wrap_angle(yaw + self.rng.uniform(-ROBOT_YAW_JITTER, ROBOT_YAW_JITTER)))
        override = self.config.emotion_override
        group = override_group(override) if override else self.rng.choice(EMOTION_GROUPS)
        spawn = self.rng.choice(self.human.room.spawn_points)
        toward = bearing_to(spawn, self.robot.xy)
        heading = toward + self.rng.choice((0.0, math.pi, math.pi / 2, -math.pi / 2)) + self.rng.uniform(-0.4, 0.4)
        self.robot.reset()
        self.human.reset(spawn, wrap_angle(heading), group)
        self.renderer.new_episode()
        self.now = 0.0
        self.steps = 0

    def start_action(self, name: str) -> None:
        self.robot.start_action(name, self.now)
        self.human.hand_touch = False
        self._eye_gaze = False

    def tick(self) -> None:
        """One tick; during an action, mutual attention (engaged human, focused robot) is remembered."""
        self._advance(1)
        if self.robot.action is not None:
            self._eye_gaze = self._eye_gaze or self.mutual_gaze()

    def action_done(self) -> bool:
        return self.now + 1e-9 >= self.robot.action_end

    def finish_action(self) -> tuple[bool, bool]:
        """End the running action; returns the events of its window: (hand touch, eye gaze)."""
        self.robot.finish_action(self.now)
        return self.human.hand_touch, self._eye_gaze

    def human_distance(self) -> float:
        return distance(self.human.xy, self.robot.xy)

    def mutual_gaze(self) -> bool:
        return self.human.engaged and self.robot.focused

    # --- simulation ---
    def _advance(self, ticks: int) -> None:
        """``ticks`` ticks of the world (the capture runs 10 between frames in one call: ~80 a step)."""
        dt, robot, human = self.config.tick_s, self.robot, self.human
        for _ in range(ticks):
            self.now += dt
            robot.tick(self.now, dt, human.xy)
            human.tick(self.now, dt, robot)

    def _capture(self) -> dict[str, np.ndarray]:
        """8 frames ``frame_interval_s`` apart, each with its face label; the robot idles meanwhile."""
        size = self.config.frame_size
        frames = np.empty((self.config.frames_per_state, size, size), np.uint8)
        self.frame_labels = []
        for index in range(self.config.frames_per_state):
            self._advance(self._ticks_per_frame)
            to_network_frame(self.render_frame(), size, out=frames[index])
            self.frame_labels.append(self.face_label())
        emotion = one_hot(majority_class(self.frame_labels, self.config.num_emotion_classes),
                          self.config.num_emotion_classes)
        return {"frames": frames, "emotion": emotion}

    def scene(self) -> Scene:
        """What a camera can see of the world now: every style renders this same scene."""
        human, robot = self.human, self.robot
        return Scene(robot.head_yaw, robot.xy, robot.yaw, human.xy, human.yaw, human.head_forward(robot), human.group)

    def render_frame(self) -> np.ndarray:
        return self.renderer.render(self.scene())

    def face_label(self) -> str:
        """``docs/human-model.md`` §6: the group's Ekman label if the face is turned to the robot and in view,
        and then under 12 m (``face_labels: distance``) or found as often as the robot's detector finds such a
        face (``recall``)."""
        human, robot = self.human, self.robot
        if not (human.faces(robot) and self.camera.in_view(robot.head_yaw, robot.xy, robot.yaw, human.xy)):
            return NO_FACE
        if self.face_recall is None:
            seen = distance(human.xy, robot.xy) < self.config.face_max_distance_m
        else:
            seen = self.label_rng.random() < self.face_recall_now()
        return GROUP_TO_EKMAN[human.group] if seen else NO_FACE

    def face_recall_now(self) -> float:
        """The measured recall of the head as the camera sees it now: its height in pixels and its yaw."""
        human, robot = self.human, self.robot
        depth, yaw = face_view(robot.xy, robot.yaw + robot.head_yaw, human.xy, human.head_forward(robot))
        height = face_height_qvga_px(self.camera.focal, self.camera.width, depth, HEAD_RADIUS_M)
        return self.face_recall(height, yaw)

    def _info(self, action, hand_touch, eye_gaze, reward, penalty) -> dict[str, Any]:
        return {
            "action": action,
            "hand_touch": hand_touch,
            "eye_gaze": eye_gaze,
            "action_reward": reward,
            "timeout_penalty": penalty,
            "emotion_group": self.human.group,
            "human_distance": self.human_distance(),
            "frame_labels": list(self.frame_labels),
            "step": self.steps,
            "sim_time": self.now,
        }
