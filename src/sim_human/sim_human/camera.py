"""The robot's camera: 320x240 grey frames of the room and the person, drawn with OpenCV.

A person is recognisable the way the Q-network needs: horizontal position (bearing within the
field of view), apparent size (distance), and orientation (a light shirt front and a face when they
face the robot, dark back and hair when turned away; the torso narrows when seen side-on). Head yaw
shifts the view. Expressions are not drawn: emotion reaches the agent only through the face labels,
which keeps the "without social signals" ablation honest. Rendering is deterministic (no noise).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from socialdqn_msgs.camera import image_fields as camera_image_fields

from sim_human.config import SimConfig
from sim_human.styles import Scene
from sim_human.world import wrap_angle

PERSON_HEIGHT_M = 1.7
HEAD_RADIUS_M = 0.11
SHOULDER_HEIGHT_M = 1.45
HIP_HEIGHT_M = 0.9


class Camera:
    def __init__(self, config: SimConfig, room_seed: int = 7) -> None:
        self.width, self.height = config.camera_width, config.camera_height
        self.cx, self.cy = self.width / 2, self.height / 2
        self.focal = self.cx / math.tan(math.radians(config.camera_hfov_deg) / 2)
        self.camera_height = config.camera_height_m
        self.half_fov = math.radians(config.camera_hfov_deg) / 2
        self.max_shift = int(math.ceil(self.focal * math.radians(config.robot_focus_yaw_deg + 2)))
        self.panorama = self._room_panorama(room_seed)

    def _room_panorama(self, seed: int) -> np.ndarray:
        """A wide strip of wall, shelves, windows and floor; head yaw selects a window of it."""
        rng = np.random.default_rng(seed)
        width = self.width + 2 * self.max_shift
        pano = np.empty((self.height, width), np.uint8)
        floor_row = int(self.cy + 22)
        pano[:28] = 205  # ceiling
        pano[28:floor_row] = 150  # wall
        floor = np.linspace(110, 70, self.height - floor_row).astype(np.uint8)
        pano[floor_row:] = floor[:, None]
        x = 0
        while x < width:  # shelves, windows and doors at fixed azimuths
            kind = rng.integers(0, 3)
            span = int(rng.integers(25, 70))
            if kind == 0:  # shelf with rows of books
                pano[60:floor_row, x:x + span] = 95
                for row in range(68, floor_row, 12):
                    pano[row:row + 2, x:x + span] = 60
            elif kind == 1:  # bright window
                pano[45:100, x:x + span] = 235
            else:  # door
                pano[55:floor_row, x:x + span // 2] = 120
            x += span + int(rng.integers(8, 40))
        return pano

    def seed(self, seed: int) -> None:
        """The flat style draws nothing at random."""

    def new_episode(self) -> None:
        """The flat style is the same in every episode."""

    def render(self, scene: Scene) -> np.ndarray:
        """One 320x240 uint8 frame (the flat style draws no expressions: ``scene.group`` is unused)."""
        shift = int(round(self.focal * scene.head_yaw))
        shift = max(-self.max_shift, min(self.max_shift, shift))
        start = self.max_shift - shift
        frame = self.panorama[:, start:start + self.width].copy()
        self._draw_person(frame, scene.robot_xy, scene.robot_yaw + scene.head_yaw, scene.human_xy, scene.human_yaw,
                          scene.human_head_yaw)
        return frame

    def _draw_person(self, frame, cam_xy, cam_yaw, human_xy, human_yaw, human_head_yaw) -> None:
        dx, dy = human_xy[0] - cam_xy[0], human_xy[1] - cam_xy[1]
        forward = dx * math.cos(cam_yaw) + dy * math.sin(cam_yaw)
        left = -dx * math.sin(cam_yaw) + dy * math.cos(cam_yaw)
        if forward < 0.3:
            return
        scale = self.focal / forward  # pixels per metre at the person's depth
        u = self.cx - scale * left
        to_camera = math.atan2(-dy, -dx)
        body_rel = wrap_angle(to_camera - human_yaw)  # 0 = chest towards the camera
        head_rel = wrap_angle(to_camera - human_head_yaw)

        def row(height_m: float) -> int:
            return int(round(self.cy + scale * (self.camera_height - height_m)))

        front = math.cos(body_rel)
        half_w = scale * (0.225 * abs(front) + 0.13 * abs(math.sin(body_rel)))
        left_x, right_x = int(round(u - half_w)), int(round(u + half_w))
        feet, hip, shoulder = row(0.0), row(HIP_HEIGHT_M), row(SHOULDER_HEIGHT_M)
        leg_w = max(1, int(round(half_w * 0.45)))
        cv2.rectangle(frame, (left_x, hip), (left_x + leg_w, feet), 40, -1)
        cv2.rectangle(frame, (right_x - leg_w, hip), (right_x, feet), 40, -1)
        cv2.rectangle(frame, (left_x, shoulder), (right_x, hip), 55, -1)
        if front > 0.15:  # shirt front: visible only from the front
            inner = max(1, int(round(half_w * 0.4 * front)))
            cv2.rectangle(frame, (int(u) - inner, shoulder), (int(u) + inner, (shoulder + hip) // 2), 175, -1)
        head_c = (int(round(u)), row(PERSON_HEIGHT_M - HEAD_RADIUS_M))
        radius = max(1, int(round(scale * HEAD_RADIUS_M)))
        face = math.cos(head_rel)
        if face > 0.15:  # a face: skin oval with eyes and mouth shifted by the head turn
            cv2.circle(frame, head_c, radius, 190, -1)
            cv2.ellipse(frame, head_c, (radius, max(1, radius // 3)), 0, 180, 360, 35, -1)  # hair line
            offset = -math.sin(head_rel) * radius * 0.5
            eye_y = head_c[1] + radius // 6
            eye_dx = max(1, int(radius * 0.38 * face))
            eye_r = max(1, radius // 6)
            cx = int(round(head_c[0] + offset))
            cv2.circle(frame, (cx - eye_dx, eye_y), eye_r, 30, -1)
            cv2.circle(frame, (cx + eye_dx, eye_y), eye_r, 30, -1)
            cv2.line(frame, (cx - eye_dx, head_c[1] + radius * 2 // 3), (cx + eye_dx, head_c[1] + radius * 2 // 3),
                     80, max(1, radius // 8))
        else:  # back of the head: hair only
            cv2.circle(frame, head_c, radius, 35, -1)

    def in_view(self, head_yaw: float, robot_xy, robot_yaw: float, target_xy) -> bool:
        """Whether a point lies inside the horizontal frustum (nothing in the room occludes)."""
        bearing = math.atan2(target_xy[1] - robot_xy[1], target_xy[0] - robot_xy[0])
        return abs(wrap_angle(bearing - robot_yaw - head_yaw)) <= self.half_fov


def to_network_frame(frame: np.ndarray, size: int = 198) -> np.ndarray:
    """Resize a camera frame to the Q-network's input: bilinear, aspect ratio ignored (as SocialDQN)."""
    return cv2.resize(frame, (size, size), interpolation=cv2.INTER_LINEAR)


IMAGE_ENCODINGS = {"mono8": 1, "rgb8": 3}


def image_fields(gray: np.ndarray, encoding: str = "mono8") -> dict:
    """sensor_msgs/Image fields for a rendered grey frame, as ``mono8`` or (like naoqi_driver2) ``rgb8``."""
    if encoding not in IMAGE_ENCODINGS:
        raise ValueError(f"encoding must be one of {tuple(IMAGE_ENCODINGS)}, not {encoding!r}")
    return camera_image_fields(gray if encoding == "mono8" else np.repeat(gray[:, :, None], 3, axis=2), encoding)
