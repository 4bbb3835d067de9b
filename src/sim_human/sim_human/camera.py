"""The robot's camera: 320x240 grey frames of the room and the person, drawn with OpenCV.

A person is recognisable the way the Q-network needs: horizontal position (bearing within the
field of view), apparent size (distance), and orientation (a light shirt front and a face when they
face the robot, dark back and hair when turned away; the torso narrows when seen side-on). Head yaw
shifts the view. Where the person lands and how big (:class:`Projection`, :class:`Figure`) is shared
by every camera style, so styles differ in looks only. The flat style (:class:`Camera`) draws no
expressions: emotion reaches the agent only through the face labels, which keeps the "without
social signals" ablation honest. Its rendering is deterministic (no noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import cv2
import numpy as np
from socialdqn_common.camera import image_fields as camera_image_fields

from sim_human.config import SimConfig
from sim_human.styles import Scene
from sim_human.world import wrap_angle

PERSON_HEIGHT_M = 1.7
HEAD_RADIUS_M = 0.11
SHOULDER_HEIGHT_M = 1.45
HIP_HEIGHT_M = 0.9
FACING_COS = 0.15  # a chest or face turned further than this from the camera shows its back
MIN_DEPTH_M = 0.3  # nearer than this (or behind) the person is not drawn
# rooms are laid out in the pixels of a frame this wide (the default capture, SimDRLSR's 320x240) and
# scaled to the camera's width, so a 640x480 frame averaged down shows what a 320x240 one does
LAYOUT_WIDTH = 320


def layout_pixels(pixels: float, scale: float) -> int:
    """A length or position laid out in a :data:`LAYOUT_WIDTH`-wide frame, in the pixels of a frame ``scale``
    times as wide (unchanged at scale 1)."""
    return int(round(pixels * scale))


@dataclass(frozen=True)
class Body:
    """A person's proportions in metres; the flat style's person is the default."""

    height_m: float = PERSON_HEIGHT_M
    head_radius_m: float = HEAD_RADIUS_M
    shoulder_m: float = SHOULDER_HEIGHT_M
    hip_m: float = HIP_HEIGHT_M
    front_half_width_m: float = 0.225  # torso half-width seen from the front ...
    side_half_width_m: float = 0.13  # ... and side-on

    def scaled(self, height_m: float, build: float) -> Body:
        """The same figure ``height_m`` tall, ``build`` times as broad."""
        k = height_m / self.height_m
        return replace(self, height_m=height_m, head_radius_m=self.head_radius_m * k, shoulder_m=self.shoulder_m * k,
                       hip_m=self.hip_m * k, front_half_width_m=self.front_half_width_m * k * build,
                       side_half_width_m=self.side_half_width_m * k * build)


class Face(NamedTuple):
    """Pixel layout of a face turned to the camera: features shift sideways with the head turn."""

    x: int  # column of the face's centre line
    eye_y: int
    eye_dx: int  # eye centres at x +- eye_dx
    eye_r: int
    mouth_y: int
    line: int  # stroke width of mouth (and brows)


class Figure(NamedTuple):
    """Where a person lands in one frame: body in pixel rows/columns, head centre and radius."""

    u: float  # column of the person's centre line
    scale: float  # pixels per metre at their depth
    front: float  # cos of the chest's angle from the camera (1: chest on, < 0: back)
    face: float  # the same for the head
    head_turn: float  # the head's angle from the camera (radians)
    half_w: float
    left_x: int
    right_x: int
    leg_w: int
    feet: int
    hip: int
    shoulder: int
    head_c: tuple[int, int]
    radius: int

    def moved(self, dx: int, dy: int) -> Figure:
        """The same figure drawn into an image whose origin is at (-dx, -dy) of the frame's."""
        return Figure(self.u + dx, self.scale, self.front, self.face, self.head_turn, self.half_w, self.left_x + dx,
                      self.right_x + dx, self.leg_w, self.feet + dy, self.hip + dy, self.shoulder + dy,
                      (self.head_c[0] + dx, self.head_c[1] + dy), self.radius)

    def face_layout(self) -> Face:
        radius = self.radius
        offset = -math.sin(self.head_turn) * radius * 0.5
        return Face(x=int(round(self.head_c[0] + offset)), eye_y=self.head_c[1] + radius // 6,
                    eye_dx=max(1, int(radius * 0.38 * self.face)), eye_r=max(1, radius // 6),
                    mouth_y=self.head_c[1] + radius * 2 // 3, line=max(1, radius // 8))


class Projection:
    """A pinhole camera ``height_m`` above the floor, pitched up by ``tilt_rad``: one for every style."""

    def __init__(self, width: int, height: int, hfov_deg: float, height_m: float, tilt_rad: float = 0.0) -> None:
        self.width, self.height = width, height
        self.hfov_deg, self.tilt_rad = hfov_deg, tilt_rad
        self.layout_scale = width / LAYOUT_WIDTH
        self.cx, self.cy = width / 2, height / 2
        self.half_fov = math.radians(hfov_deg) / 2
        self.focal = self.cx / math.tan(self.half_fov)
        self.height_m = height_m
        self.horizon = self.cy + self.focal * math.tan(tilt_rad)  # the row of points at the camera's height

    def from_layout(self, pixels: float) -> int:
        """:func:`layout_pixels` for this frame."""
        return layout_pixels(pixels, self.layout_scale)

    def at_layout(self) -> Projection:
        """The same camera with a :data:`LAYOUT_WIDTH`-wide frame (itself at that width)."""
        if self.width == LAYOUT_WIDTH:
            return self
        return Projection(LAYOUT_WIDTH, int(round(self.height / self.layout_scale)), self.hfov_deg, self.height_m,
                          self.tilt_rad)

    def max_shift(self, yaw_deg: float) -> int:
        """Columns the view moves when the head turns ``yaw_deg`` (the background strip's margin), taken
        from the layout's frame so that strips of every size span the same azimuths."""
        layout = self.at_layout()
        return self.from_layout(math.ceil(layout.focal * math.radians(yaw_deg)))

    def shift(self, head_yaw: float, max_shift: int) -> int:
        shift = int(round(self.focal * head_yaw))
        return max(-max_shift, min(max_shift, shift))

    def figure(self, scene: Scene, body: Body) -> Figure | None:
        """The person of ``scene`` with proportions ``body``, or None when they are behind the camera."""
        cam_yaw = scene.robot_yaw + scene.head_yaw
        cos_yaw, sin_yaw = math.cos(cam_yaw), math.sin(cam_yaw)
        dx, dy = scene.human_xy[0] - scene.robot_xy[0], scene.human_xy[1] - scene.robot_xy[1]
        forward = dx * cos_yaw + dy * sin_yaw
        if forward < MIN_DEPTH_M:
            return None
        left = -dx * sin_yaw + dy * cos_yaw
        scale = self.focal / forward
        u = self.cx - scale * left
        to_camera = math.atan2(-dy, -dx)
        body_rel = wrap_angle(to_camera - scene.human_yaw)  # 0 = chest towards the camera
        head_rel = wrap_angle(to_camera - scene.human_head_yaw)
        horizon, height_m = self.horizon, self.height_m  # a height h lands on row horizon + scale * (height_m - h)
        front = math.cos(body_rel)
        half_w = scale * (body.front_half_width_m * abs(front) + body.side_half_width_m * abs(math.sin(body_rel)))
        return Figure(u, scale, front, math.cos(head_rel), head_rel, half_w, int(round(u - half_w)),
                      int(round(u + half_w)), max(1, int(round(half_w * 0.45))),
                      int(round(horizon + scale * (height_m - 0.0))),
                      int(round(horizon + scale * (height_m - body.hip_m))),
                      int(round(horizon + scale * (height_m - body.shoulder_m))),
                      (int(round(u)), int(round(horizon + scale * (height_m - (body.height_m - body.head_radius_m))))),
                      max(1, int(round(scale * body.head_radius_m))))


class Camera:
    """The flat style: one fixed room and a flat-shaded person; also the geometry face labels use."""

    def __init__(self, config: SimConfig, room_seed: int = 7) -> None:
        self.projection = Projection(config.camera_width, config.camera_height, config.camera_hfov_deg,
                                     config.camera_height_m)
        self.width, self.height = self.projection.width, self.projection.height
        self.cx, self.cy = self.projection.cx, self.projection.cy
        self.focal = self.projection.focal
        self.camera_height = self.projection.height_m
        self.half_fov = self.projection.half_fov
        self.max_shift = self.projection.max_shift(config.robot_focus_yaw_deg + 2)
        self.body = Body()
        self.panorama = self._room_panorama(room_seed)

    def _room_panorama(self, seed: int) -> np.ndarray:
        """A wide strip of wall, shelves, windows and floor; head yaw selects a window of it. It is laid
        out in the pixels of a :data:`LAYOUT_WIDTH`-wide frame and scaled to this one, so every camera
        mode sees the same room."""
        rng = np.random.default_rng(seed)
        width = self.width + 2 * self.max_shift
        at = self.projection.from_layout
        pano = np.empty((self.height, width), np.uint8)
        floor_row = int(self.cy + 22 * self.projection.layout_scale)
        pano[:at(28)] = 205  # ceiling
        pano[at(28):floor_row] = 150  # wall
        floor = np.linspace(110, 70, self.height - floor_row).astype(np.uint8)
        pano[floor_row:] = floor[:, None]
        x = 0
        while at(x) < width:  # shelves, windows and doors at fixed azimuths
            kind = rng.integers(0, 3)
            span = int(rng.integers(25, 70))
            columns = slice(at(x), at(x + span))
            if kind == 0:  # shelf with rows of books
                pano[at(60):floor_row, columns] = 95
                row = 68
                while at(row) < floor_row:
                    pano[at(row):at(row + 2), columns] = 60
                    row += 12
            elif kind == 1:  # bright window
                pano[at(45):at(100), columns] = 235
            else:  # door
                pano[at(55):floor_row, at(x):at(x + span // 2)] = 120
            x += span + int(rng.integers(8, 40))
        return pano

    def seed(self, seed: int) -> None:
        """The flat style draws nothing at random."""

    def new_episode(self) -> None:
        """The flat style is the same in every episode."""

    def get_state(self) -> dict[str, Any]:
        return {}  # nothing random to resume

    def set_state(self, state: dict[str, Any]) -> None:
        """Nothing to restore."""

    def render(self, scene: Scene) -> np.ndarray:
        """One 320x240 uint8 frame (the flat style draws no expressions: ``scene.group`` is unused)."""
        start = self.max_shift - self.projection.shift(scene.head_yaw, self.max_shift)
        frame = self.panorama[:, start:start + self.width].copy()
        figure = self.projection.figure(scene, self.body)
        if figure is not None:
            self._draw_person(frame, figure)
        return frame

    @staticmethod
    def _draw_person(frame: np.ndarray, fig: Figure) -> None:
        left_x, right_x, hip, shoulder = fig.left_x, fig.right_x, fig.hip, fig.shoulder
        cv2.rectangle(frame, (left_x, hip), (left_x + fig.leg_w, fig.feet), 40, -1)
        cv2.rectangle(frame, (right_x - fig.leg_w, hip), (right_x, fig.feet), 40, -1)
        cv2.rectangle(frame, (left_x, shoulder), (right_x, hip), 55, -1)
        if fig.front > FACING_COS:  # shirt front: visible only from the front
            inner = max(1, int(round(fig.half_w * 0.4 * fig.front)))
            cv2.rectangle(frame, (int(fig.u) - inner, shoulder), (int(fig.u) + inner, (shoulder + hip) // 2), 175, -1)
        radius = fig.radius
        if fig.face > FACING_COS:  # a face: skin oval with eyes and mouth shifted by the head turn
            face = fig.face_layout()
            cv2.circle(frame, fig.head_c, radius, 190, -1)
            cv2.ellipse(frame, fig.head_c, (radius, max(1, radius // 3)), 0, 180, 360, 35, -1)  # hair line
            cv2.circle(frame, (face.x - face.eye_dx, face.eye_y), face.eye_r, 30, -1)
            cv2.circle(frame, (face.x + face.eye_dx, face.eye_y), face.eye_r, 30, -1)
            cv2.line(frame, (face.x - face.eye_dx, face.mouth_y), (face.x + face.eye_dx, face.mouth_y), 80, face.line)
        else:  # back of the head: hair only
            cv2.circle(frame, fig.head_c, radius, 35, -1)

    def in_view(self, head_yaw: float, robot_xy, robot_yaw: float, target_xy) -> bool:
        """Whether a point lies inside the horizontal frustum (nothing in the room occludes)."""
        bearing = math.atan2(target_xy[1] - robot_xy[1], target_xy[0] - robot_xy[0])
        return abs(wrap_angle(bearing - robot_yaw - head_yaw)) <= self.half_fov


IMAGE_ENCODINGS = {"mono8": 1, "rgb8": 3}


def image_fields(gray: np.ndarray, encoding: str = "mono8") -> dict:
    """sensor_msgs/Image fields for a rendered grey frame, as ``mono8`` or (like naoqi_driver2) ``rgb8``."""
    if encoding not in IMAGE_ENCODINGS:
        raise ValueError(f"encoding must be one of {tuple(IMAGE_ENCODINGS)}, not {encoding!r}")
    return camera_image_fields(gray if encoding == "mono8" else np.repeat(gray[:, :, None], 3, axis=2), encoding)
