"""Simulator configuration: SimDRLSR's C# defaults (from ``data/parameters.json``) plus our choices
for the values the sources leave open (``docs/human-model.md`` §10), all overridable."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from functools import cache
from typing import Any

from socialdqn_common.emotions import DEFAULT_FACE_LABELS, DEFAULT_FACE_RECALL_CAMERA, FACE_LABELS, override_group
from socialdqn_common.settings import dataclass_from_dict
from socialdqn_common.state import FRAME_SIZE, MAX_STEPS

from sim_human.face_recall import RESOLUTIONS
from sim_human.styles import STYLES
from sim_human.tables import data_dir


@cache
def simdrlsr_parameters() -> dict[str, Any]:
    with open(data_dir() / "parameters.json") as handle:
        return json.load(handle)


def _p(section: str, key: str) -> Any:
    return simdrlsr_parameters()[section][key]


_HUMAN = "human_AvatarBehaviors_1b1af88"
IDLE_ACTION_RULES = ("reacted", "robot_last")  # what a human perceives between robot actions (SimHuman)
ROBOT_PLACEMENT_MODES = ("fixed", "random")  # where the robot stands each episode (SocialEnv.reset_world)
# The world of a run config that names neither: every run before 2026-12-16 (the rule fix and the
# calibration), so an older run folder evaluates and resumes in the world it was trained in
PRE_CALIBRATION_WORLD = {"room_scale": 1.0, "idle_action_rule": "robot_last"}
_FACE = "face_detection_EventDetector_1b1af88"
_ROBOT = "robot_RobotInteraction_2917947b"
_CAPTURE = "camera_capture_ConfigureSaveImage_RLAgent"


# Accepted ranges of the randomized style's fields (SimConfig.dr_*): all ranges stay within what
# Pepper's top camera and a real room plausibly give.
DR_BOUNDS: dict[str, tuple[float, float]] = {
    "dr_strength": (0.0, 1.0), "dr_camera_height_m": (0.0, 0.2), "dr_camera_tilt_deg": (0.0, 15.0),
    "dr_hfov_deg": (0.0, 5.0), "dr_exposure_stops": (0.0, 3.0), "dr_gamma": (0.0, 1.0), "dr_contrast": (0.0, 0.9),
    "dr_photo_textures": (0.0, 1.0), "dr_distractors": (0, 12), "dr_person_height_m": (0.0, 0.3),
    "dr_build": (0.0, 0.5), "dr_flicker": (0.0, 0.3), "dr_noise_std": (0.0, 30.0), "dr_blur_px": (0.0, 4.0),
    "dr_motion_blur": (0.0, 1.0), "dr_compression": (0.0, 1.0),
}


@dataclass
class SimConfig:
    """Everything the simulated world needs. Defaults marked *(choice)* are ours, not SimDRLSR's."""

    # --- from SimDRLSR's C# defaults (parameters.json) ---
    close_distance_m: float = field(default_factory=lambda: _p(_HUMAN, "closeDistance_m"))
    far_distance_m: float = field(default_factory=lambda: _p(_HUMAN, "farDistance_m"))
    human_vision_angle_deg: float = field(default_factory=lambda: _p(_HUMAN, "visionAngle_deg"))
    reaction_wait_s: float = field(default_factory=lambda: _p(_HUMAN, "waitTime_ms") / 1000)
    tolerance_s: float = field(default_factory=lambda: _p(_HUMAN, "maxToleranceTime_ms") / 1000)
    perceived_action_hold_s: float = field(default_factory=lambda: _p(_HUMAN, "maxActionTime_ms") / 1000)
    # between robot actions the human perceives ("reacted") the last action it reacted to while its last
    # evaluation during a robot action is at most perceived_action_hold_s old (AvatarBehaviors.cs), else
    # Wait; "robot_last": the robot's own last action for that long after it ended (before 2026-12-16)
    idle_action_rule: str = "reacted"
    reach_tolerance_m: float = field(default_factory=lambda: _p("human_movement_AgentMovement", "distanceToReach_m"))
    face_max_distance_m: float = field(default_factory=lambda: _p(_FACE, "faceMaxDistance_m"))
    # (choice) "distance": SimDRLSR's cut at face_max_distance_m; "recall": labelled with the robot
    # detector's measured recall at the head's size in pixels and its yaw (sim_human.face_recall)
    face_labels: str = DEFAULT_FACE_LABELS
    # (choice) the camera mode whose measured recall "recall" follows: qvga, vga
    face_recall_camera: str = DEFAULT_FACE_RECALL_CAMERA
    facing_dot_threshold: float = field(default_factory=lambda: _p(_FACE, "facing_dot_threshold"))
    head_ik_max_angle_deg: float = 90.0  # AgentHeadMovement: target within 90 deg of body forward
    head_ik_max_distance_m: float = 10.0  # ... and closer than 10 m
    robot_focus_yaw_deg: float = 22.0  # RobotInteraction: +-22 deg of the neutral head pose
    search_offset_h_deg: float = field(default_factory=lambda: _p(_ROBOT, "horizontalSearchOffSet_deg"))
    action_min_duration_s: float = field(default_factory=lambda: _p(_ROBOT, "actionDuration_s"))
    wait_look_period_s: float = field(default_factory=lambda: _p(_ROBOT, "wait_random_look_period_s"))
    frames_per_state: int = field(default_factory=lambda: _p(_CAPTURE, "numberOfPictures"))
    frame_interval_s: float = field(default_factory=lambda: _p(_CAPTURE, "timeBetweenCaptures_s"))
    camera_width: int = field(default_factory=lambda: _p(_CAPTURE, "width"))
    camera_height: int = field(default_factory=lambda: _p(_CAPTURE, "height"))

    # --- our choices for SimDRLSR's unknowns ---
    camera_hfov_deg: float = 56.3  # (choice) Pepper's top camera
    robot_placement: str = "fixed"  # (choice) fixed: the hall's end, facing in; random: world.ROBOT_PLACEMENTS
    # (choice, calibrated 2026-12-16) the hall's size: 0.5 is 10 x 6 m, where the random policy scores the paper's
    # -20.8 and a visible person stands 30 / 50 / 20 % close / middle / far as in SimDRLSR's frames; 1.0 is the
    # 20 x 12 m hall of every run before that (docs/simulator.md, "Calibration")
    room_scale: float = 0.5
    walk_speed_mps: float = 1.2  # (choice) 1.0-1.4 m/s
    offer_window_s: tuple[float, float] = (0.5, 3.0)  # (choice) "Try Handshake" after the HS action starts
    handshake_close_s: float = 1.0  # (choice) closing motion after a touch; the action ends after it
    neck_time_constant_s: float = 0.5  # (choice) head lerp; Unity's 0.1*dt per frame is frame-rate bound
    camera_height_m: float = 1.15  # (choice) Pepper's top camera
    tick_s: float = 0.1  # (choice) simulated-time resolution of the world update
    alternate_neutral_hsclose: bool = False  # use the ad04963 Neutral HSClose row (10/0/0/0/90)
    emotion_override: str | None = None  # fix the group for every episode (group or Ekman name)
    camera_style: str = "flat"  # how frames are drawn (sim_human.styles); training may not use "heldout"
    # --- the "randomized" style's domain randomization (sim_human.randomized); ranges in DR_BOUNDS ---
    dr_strength: float = 1.0  # scales every continuous range below (0: nominal camera, light, body; no artefacts)
    dr_camera_height_m: float = 0.05  # per episode: camera_height_m +- this (Pepper's top camera, 1.10-1.20 m)
    dr_camera_tilt_deg: float = 3.0  # per episode: camera pitch +- this
    dr_hfov_deg: float = 1.5  # per episode: camera_hfov_deg +- this
    dr_exposure_stops: float = 0.6  # per episode: exposure x 2^(+- this)
    dr_gamma: float = 0.3  # per episode: response gamma exp(+- this)
    dr_contrast: float = 0.3  # per episode: contrast 1 +- this about mid grey
    dr_photo_textures: float = 0.5  # per episode: chance that a wall or floor is a photograph (else a pattern)
    dr_distractors: int = 5  # per episode: up to this many objects in the room
    dr_person_height_m: float = 0.15  # per episode: the person's height 1.7 m +- this
    dr_build: float = 0.2  # per episode: the person's breadth x (1 +- this)
    dr_flicker: float = 0.05  # per frame: brightness +- this x 128 grey levels (exposure flicker)
    dr_noise_std: float = 6.0  # per episode: sensor noise sigma up to this many grey levels (a new patch per frame)
    dr_blur_px: float = 1.0  # per episode: defocus sigma up to this many pixels (a box blur of that sigma)
    dr_motion_blur: float = 0.05  # per frame: chance of a horizontal motion smear (3 or 5 px)
    dr_compression: float = 0.3  # per episode: chance of 8x8-block compression (losing 20-80 % of their detail)

    # --- the agent-facing episode ---
    max_steps: int = MAX_STEPS  # truncation (not termination) after this many steps
    frame_size: int = FRAME_SIZE  # the Q-network's input size (bilinear resize, aspect ratio ignored)
    num_emotion_classes: int = 4  # 2, 4 or 8 (see socialdqn_common.emotions)

    def __post_init__(self) -> None:
        if self.num_emotion_classes not in (2, 4, 8):
            raise ValueError(f"num_emotion_classes must be 2, 4 or 8, not {self.num_emotion_classes}")
        if self.emotion_override is not None:
            override_group(self.emotion_override)  # validates, with the accepted names in the error
        if self.camera_style not in STYLES:
            raise ValueError(f"camera_style must be one of {STYLES}, not {self.camera_style!r}")
        if not 0.2 <= self.room_scale <= 2.0:
            raise ValueError(f"room_scale must be in [0.2, 2.0], not {self.room_scale!r}")
        if self.robot_placement not in ROBOT_PLACEMENT_MODES:
            raise ValueError(f"robot_placement must be one of {ROBOT_PLACEMENT_MODES}, not {self.robot_placement!r}")
        if self.idle_action_rule not in IDLE_ACTION_RULES:
            raise ValueError(f"idle_action_rule must be one of {IDLE_ACTION_RULES}, not {self.idle_action_rule!r}")
        if self.face_labels not in FACE_LABELS:
            raise ValueError(f"face_labels must be one of {FACE_LABELS}, not {self.face_labels!r}")
        if self.face_recall_camera not in RESOLUTIONS:
            raise ValueError(f"face_recall_camera must be one of {tuple(RESOLUTIONS)}, not {self.face_recall_camera!r}")
        for name, (low, high) in DR_BOUNDS.items():
            if not low <= getattr(self, name) <= high:
                raise ValueError(f"{name} must be in [{low}, {high}], not {getattr(self, name)!r}")
        if not 0 < self.tick_s <= 0.5:
            raise ValueError("tick_s must be in (0, 0.5] s")
        if not self.frame_interval_s > 0:  # the spacing of a state's frames (checks divide by it)
            raise ValueError(f"frame_interval_s must be > 0, not {self.frame_interval_s!r}")
        self.offer_window_s = tuple(float(v) for v in self.offer_window_s)  # type: ignore[assignment]

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> SimConfig:
        return dataclass_from_dict(cls, values, "simulator")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["offer_window_s"] = list(self.offer_window_s)
        return out
