"""The held-out camera style: a room of photographs and real photographed people, seen by another camera.

It exists only to measure visual transfer (``socialdqn evaluate RUN --style heldout``): no training
preset may select it (``socialdqn_agent.config``) and training never imports this module. What it
keeps from the flat style is what a camera can really show: the person stands at the same bearing,
at the height in pixels that the distance gives, shows the front (face, expression) or the back, and
is narrower side-on. Everything else differs from the training styles:

- **Room**: a far wall of wallpaper and framed pictures, a ceiling with light panels and a tiled
  floor in perspective, built only from scikit-image photos the randomized style does not use
  (:data:`ROOM_PHOTOS`); each episode sees another part of it.
- **People**: scikit-image's astronaut (upper body, front view) and cameraman (side view), cut out
  by hand-traced outlines, scaled so the head (top to chin) is 0.22 m, with legs textured from the
  photo below its edge. The back view is the mirrored, darkened cut-out with hair over the face.
- **Expression**: the photographed mouth corners are warped up (positive), level (neutral) or down
  (negative) by :func:`warp_mouth`. Limits: only the mouth corners move (no eyes, brows or teeth);
  the astronaut's photo smiles, so her neutral is a flattened smile; the cameraman is in profile, so
  one corner shows; and at a few metres the warp is under a pixel.
- **Camera**: colour to grey with this sensor's weights (:data:`GREY_WEIGHTS`), exposure and gamma
  per episode, vignetting, Gaussian read noise and JPEG compression (8x8 blocking) per frame.

All randomness comes from the style's own seeded stream (same seed, same frames), never the world's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import cv2
import numpy as np
from skimage import data

from sim_human.camera import FACING_COS, PERSON_HEIGHT_M, Camera, layout_pixels
from sim_human.config import SimConfig
from sim_human.styles import Scene
from sim_human.tables import EMOTION_GROUPS

WALLPAPER, FLOOR_TILES = "immunohistochemistry", "coins"
PICTURES = ("chelsea", "hubble_deep_field", "rocket", "retina", "horse", "coffee", "chelsea", "rocket")  # on the wall
ROOM_PHOTOS = tuple(dict.fromkeys((WALLPAPER, FLOOR_TILES, *PICTURES)))  # none is a randomized-style texture
GREY_WEIGHTS = (0.5, 0.3, 0.2)  # R, G, B of this camera's grey (BT.601 is 0.299, 0.587, 0.114)
HEAD_M = 0.22  # head top to chin of the photographed people
PX_PER_M = 320.0  # the people's base resolution, above the 299 px/m of a person 1 m from Pepper's camera
MIP_LEVELS = 5  # 320, 160, 80, 40, 20 px/m: a cut-out is never shrunk to under half its height (no aliasing)
SIDE_WIDTH = 0.55  # a person seen side-on is this fraction of their frontal width
BACK_SHADE = 0.55  # the back view's darkening
MOUTH_LIFT_M = {"positive": 0.010, "neutral": 0.0, "negative": -0.010}  # mouth corners above the level
WALL_DISTANCE_M, CEILING_M = 19.0, 4.5  # the hall's far wall and ceiling
ROOM_SLACK_PX = 240  # room wider than the head's sweep: each episode starts elsewhere in it
NOISE_PATTERNS, NOISE_PAD = 8, 16  # read noise: shifted windows of a few fixed fields
VIGNETTE = 0.45  # light lost in the frame's corners


@dataclass(frozen=True)
class Photo:
    """A photographed person and the landmarks their cut-out needs, in the photo's pixels."""

    name: str  # a scikit-image data function
    outline: tuple[tuple[int, int], ...]  # hand-traced around the person
    head_top: int  # row of the top of the hair
    chin: int  # row of the chin
    anchor_x: int  # column the person stands on (the legs are centred on it)
    head: tuple[int, int, int, int]  # ellipse (cx, cy, half width, half height) the back view covers with hair
    mouth_corners: tuple[tuple[int, int], ...]
    own_smile_m: float  # how far the photo's corners already sit above level
    hair: tuple[int, int, int, int]  # x0, y0, x1, y1 of a patch of hair
    legs: tuple[int, int, int, int]  # x0, y0, x1, y1 of the cloth the legs are textured with
    dark_below: int | None = None  # keep only pixels darker than this (a dark coat on grass), except the face
    face: tuple[tuple[int, int], ...] = ()  # skin kept whatever its brightness


PEOPLE = (
    Photo("astronaut",
          outline=((225, 14), (262, 20), (296, 55), (303, 95), (293, 128), (270, 140), (266, 170), (278, 178),
                   (300, 205), (307, 240), (305, 255), (345, 270), (358, 300), (362, 340), (330, 345), (300, 370),
                   (285, 410), (279, 460), (277, 512), (20, 512), (18, 400), (25, 330), (45, 280), (75, 248),
                   (115, 230), (112, 195), (130, 165), (160, 150), (170, 135), (155, 110), (152, 75), (170, 38),
                   (195, 20)),
          head_top=15, chin=187, anchor_x=200, head=(227, 100, 76, 88), mouth_corners=((202, 141), (246, 141)),
          own_smile_m=0.006, hair=(190, 25, 270, 70), legs=(40, 400, 130, 500)),
    Photo("camera",
          outline=((200, 62), (240, 68), (262, 95), (268, 125), (258, 140), (250, 160), (245, 180), (238, 198),
                   (262, 203), (300, 215), (305, 250), (285, 265), (275, 280), (240, 315), (185, 350), (152, 400),
                   (150, 512), (0, 512), (0, 245), (40, 200), (85, 150), (130, 110), (165, 85)),
          head_top=64, chin=197, anchor_x=140, head=(213, 130, 55, 68), mouth_corners=((233, 181),),
          own_smile_m=0.0, hair=(175, 80, 235, 115), legs=(10, 400, 90, 500), dark_below=90,
          face=((175, 110), (262, 100), (262, 130), (250, 150), (247, 178), (238, 198), (215, 205), (190, 190),
                (170, 160))),
)


def to_grey(image: np.ndarray) -> np.ndarray:
    """This camera's grey (float32, 0-255): :data:`GREY_WEIGHTS`, not the usual luma."""
    if image.ndim == 2:
        return (image.astype(np.float32) * 255.0) if image.dtype == bool else image.astype(np.float32)
    return image[..., :3].astype(np.float32) @ np.asarray(GREY_WEIGHTS, np.float32)


def warp_mouth(image: np.ndarray, corners, lift_px: float, sigma_px: float) -> np.ndarray:
    """Move the pixels around each mouth corner ``lift_px`` up (negative: down), fading over ``sigma_px``.

    A backward map: out(x, y) = in(x, y + lift * w), w a Gaussian of the distance to the nearest corner,
    so a corner's own pixel ends up ``s`` higher where ``s = lift * exp(-s^2 / (2 sigma^2))``.
    """
    height, width = image.shape[:2]
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    weight = np.zeros((height, width), np.float32)
    for x, y in corners:
        weight = np.maximum(weight, np.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * sigma_px ** 2)))
    return cv2.remap(image, xs, ys + lift_px * weight, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _polygon(shape: tuple[int, int], points) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.asarray(points, np.int32)], 255)
    return mask > 0


def _cut_out(photo: Photo, rgb: np.ndarray) -> np.ndarray:
    """The person's mask: the outline, less the light background around the head, holes filled."""
    shape = rgb.shape[:2]
    colour = rgb if rgb.ndim == 3 else np.repeat(rgb[..., None], 3, axis=2)
    hsv = cv2.cvtColor(colour, cv2.COLOR_RGB2HSV)
    face = _polygon(shape, photo.face) if photo.face else np.zeros(shape, bool)
    mask = _polygon(shape, photo.outline)
    if photo.dark_below is not None:
        mask &= (hsv[..., 2] < photo.dark_below) | face
    background = (hsv[..., 2] > 170) & (hsv[..., 1] < 50) & ~face
    background[photo.chin + 13:] = False  # below the head light areas are clothing (straps, collars)
    mask = cv2.morphologyEx((mask & ~background).astype(np.uint8) * 255, cv2.MORPH_CLOSE, np.ones((9, 9), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
    largest = (labels == 1 + int(np.argmax(stats[1:count, cv2.CC_STAT_AREA]))).astype(np.uint8)
    contours, _ = cv2.findContours(largest, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return cv2.drawContours(np.zeros_like(largest), contours, -1, 255, -1)


def _with_hair(grey: np.ndarray, photo: Photo, hair: np.ndarray) -> np.ndarray:
    """The head seen from behind: its ellipse covered with the photo's own hair."""
    cx, cy, ax, ay = photo.head
    out = grey.copy()
    ellipse = np.zeros(grey.shape, np.uint8)
    cv2.ellipse(ellipse, (cx, cy), (ax, ay), 0, 0, 360, 255, -1)
    patch = cv2.resize(hair, (2 * ax + 1, 2 * ay + 1), interpolation=cv2.INTER_LINEAR)
    ys, xs = np.nonzero(ellipse)
    out[ys, xs] = patch[ys - (cy - ay), xs - (cx - ax)]
    return out


def _standing(photo: Photo, grey: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(grey, alpha) of the whole person at :data:`PX_PER_M`, head top at row 0, feet at the last row.

    Columns are centred on the anchor; below the photo the clothing continues to the hips (its last
    row's outline fading into the legs' width), then two legs of the photo's cloth, then shoes.
    """
    ratio = PX_PER_M * HEAD_M / (photo.chin - photo.head_top)
    half = max(photo.anchor_x, grey.shape[1] - photo.anchor_x)
    pad = ((0, 0), (half - photo.anchor_x, half - (grey.shape[1] - photo.anchor_x)))
    layers = np.stack([np.pad(grey[photo.head_top:], pad), np.pad(alpha[photo.head_top:], pad)], axis=-1)
    width = int(round(2 * half * ratio))
    top = cv2.resize(layers, (width, int(round(layers.shape[0] * ratio))), interpolation=cv2.INTER_AREA)
    rows = int(round(PERSON_HEIGHT_M * PX_PER_M))
    photo_rows = min(rows, top.shape[0])
    person = np.zeros((rows, width, 2), np.float32)
    person[:photo_rows] = top[:photo_rows]
    x0, y0, x1, y1 = photo.legs
    leg_w, gap = int(round(0.14 * PX_PER_M)), int(round(0.05 * PX_PER_M))
    left, right = width // 2 - gap // 2 - leg_w, width // 2 + gap // 2 + leg_w
    hip = max(photo_rows, rows - int(round(0.85 * PX_PER_M)))
    cloth = cv2.resize(grey[y0:y1, x0:x1], (width, rows - photo_rows), interpolation=cv2.INTER_AREA)
    person[photo_rows:, :, 0] = cloth
    fade = np.linspace(1.0, 0.0, hip - photo_rows, dtype=np.float32)[:, None]
    person[photo_rows:hip, :, 1] = top[photo_rows - 1, :, 1][None, :] * fade
    person[photo_rows:hip, left:right, 1] = 255.0
    person[hip:, left:left + leg_w, 1] = person[hip:, right - leg_w:right, 1] = 255.0
    shoes = rows - int(round(0.07 * PX_PER_M))
    person[shoes:, :, 0] *= 0.35
    return person


Views = dict[tuple[bool, str], tuple[np.ndarray, ...]]
"""Every view of one person as (grey, alpha) uint8 mip levels: ``views[(front, head)][level]``, where
``head`` is an emotion group (the face shows its expression) or ``"hair"`` (the head turned away)."""


@cache
def person_views(index: int) -> Views:
    photo = PEOPLE[index]
    rgb = getattr(data, photo.name)()
    grey, alpha = to_grey(rgb), _cut_out(photo, rgb).astype(np.float32)
    x0, y0, x1, y1 = photo.hair
    hair = grey[y0:y1, x0:x1]
    px_per_m = (photo.chin - photo.head_top) / HEAD_M
    sigma = 0.012 * px_per_m

    def standing(image: np.ndarray) -> np.ndarray:
        return _standing(photo, image, alpha)

    fronts = {group: standing(warp_mouth(grey, photo.mouth_corners, (MOUTH_LIFT_M[group] - photo.own_smile_m)
                                         * px_per_m, sigma)) for group in EMOTION_GROUPS}
    front_hair = standing(_with_hair(grey, photo, hair))
    back = front_hair[:, ::-1].copy()
    back[..., 0] *= BACK_SHADE
    neck = int(round(PX_PER_M * HEAD_M))
    views = {(True, "hair"): front_hair, (False, "hair"): back}
    for group, front in fronts.items():
        views[(True, group)] = front
        turned = back.copy()
        turned[:neck] = front[:neck, ::-1]  # body away, face towards the camera
        views[(False, group)] = turned
    return {key: _mips(view) for key, view in views.items()}


def _mips(view: np.ndarray) -> tuple[np.ndarray, ...]:
    levels = [np.clip(np.rint(view), 0, 255).astype(np.uint8)]
    for _ in range(1, MIP_LEVELS):
        height, width = levels[-1].shape[:2]
        levels.append(cv2.resize(levels[-1], (max(1, width // 2), max(1, height // 2)), interpolation=cv2.INTER_AREA))
    return tuple(levels)


def _texture(name: str, size: int) -> np.ndarray:
    image = to_grey(getattr(data, name)())
    return cv2.resize(image, (size, int(round(size * image.shape[0] / image.shape[1]))), interpolation=cv2.INTER_AREA)


@cache
def room_panorama(width: int, height: int, focal: float, camera_height: float, scale: float = 1.0) -> np.ndarray:
    """The held-out hall as a strip wider than the camera's sweep: ceiling, wall with pictures, floor.
    Sizes on the wall are in a :data:`~sim_human.camera.LAYOUT_WIDTH`-wide frame's pixels, times ``scale``."""

    def at(pixels: float) -> int:
        return layout_pixels(pixels, scale)

    cy = height / 2
    ceiling_row = int(round(cy - focal * (CEILING_M - camera_height) / WALL_DISTANCE_M))
    floor_row = int(round(cy + focal * camera_height / WALL_DISTANCE_M))
    pano = np.empty((height, width), np.float32)
    wall = _texture(WALLPAPER, at(96))
    tiles = np.tile(wall, (height // wall.shape[0] + 1, width // wall.shape[1] + 1))[:height, :width]
    pano[:] = 120 + 0.45 * (tiles - tiles.mean())
    rows = np.arange(ceiling_row, dtype=np.float32)
    pano[:ceiling_row] = (60 + 50 * rows / max(1, ceiling_row))[:, None]
    for depth in (10.0, 13.0, 16.0):  # rows of light panels, nearer ones higher and thicker
        row = int(round(cy - focal * (CEILING_M - camera_height) / depth))
        thick = max(2, int(round(focal * 0.3 / depth)))
        panel = 20
        while at(panel) < width:
            x = at(panel)
            pano[max(0, row - thick):row, x:x + int(focal * 1.2 / depth)] = 235
            panel += 90
    x, border = at(14), at(3)
    for name in PICTURES:
        picture = _texture(name, at(70 if name != "hubble_deep_field" else 120))[:at(48)]
        top = ceiling_row + at(8)
        span = min(picture.shape[1], width - x - at(4))
        if span <= 0:
            break
        pano[top - border:top + picture.shape[0] + border, x - border:x + span + border] = 30  # the frame
        pano[top:top + picture.shape[0], x:x + span] = picture[:, :span]
        x += span + at(38)
    depth_rows = np.arange(floor_row, height, dtype=np.float32) + 0.5 - cy
    depth = focal * camera_height / depth_rows  # metres to the floor seen in each row
    lateral = (np.arange(width, dtype=np.float32) - width / 2)[None, :] * depth[:, None] / focal
    tiles_px_per_m = 60.0
    coins = _texture(FLOOR_TILES, 192)
    map_x = np.mod(lateral * tiles_px_per_m, coins.shape[1]).astype(np.float32)
    map_y = np.broadcast_to(np.mod(depth * tiles_px_per_m, coins.shape[0])[:, None], map_x.shape).astype(np.float32)
    floor = cv2.remap(coins, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    pano[floor_row:] = 0.6 * floor + 20 * (1 - depth_rows[:, None] / depth_rows[-1])
    return np.clip(np.rint(pano), 0, 255).astype(np.uint8)


@cache
def _noise_fields(height: int, width: int, pad: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    return rng.standard_normal((NOISE_PATTERNS, height + pad, width + pad), np.float32)


@cache
def _vignette(height: int, width: int) -> np.ndarray:
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    r2 = ((xs + 0.5 - width / 2) ** 2 + (ys + 0.5 - height / 2) ** 2) / ((width / 2) ** 2 + (height / 2) ** 2)
    return 1.0 - VIGNETTE * r2


class HeldoutCamera:
    """The held-out style's renderer (:class:`sim_human.styles.Renderer`).

    ``camera`` (the flat style) gives the geometry, so ``config`` adds nothing here.
    """

    def __init__(self, config: SimConfig, camera: Camera) -> None:
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self._at = camera.projection.from_layout  # the room and the draws below are in a layout frame's pixels
        scale = camera.projection.layout_scale
        self.panorama = room_panorama(camera.width + 2 * camera.max_shift + self._at(ROOM_SLACK_PX), camera.height,
                                      camera.focal, camera.camera_height, scale)
        self.people = tuple(person_views(index) for index in range(len(PEOPLE)))
        self.noise_fields = _noise_fields(self.height, self.width, math.ceil(NOISE_PAD * scale))
        self.vignette = _vignette(self.height, self.width)
        self.seed(0)
        self.new_episode()

    def seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def get_state(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}  # every draw comes from it when asked for

    def set_state(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]

    def new_episode(self) -> None:
        """Who walks in, where the room starts, and this episode's exposure, gamma, noise and compression."""
        rng = self.rng
        self.person = self.people[int(rng.integers(len(self.people)))]
        self.room_offset = self._at(int(rng.integers(ROOM_SLACK_PX + 1)))
        self.gain = (self.vignette * rng.uniform(0.75, 1.2)).astype(np.float32)
        self.tone = np.clip(255.0 * (np.arange(256) / 255.0) ** rng.uniform(0.8, 1.25), 0, 255).astype(np.uint8)
        self.noise = self.noise_fields * np.float32(rng.uniform(2.0, 5.0))  # read noise, grey levels
        self.jpeg_quality = int(rng.integers(20, 46))

    def render(self, scene: Scene) -> np.ndarray:
        return self.expose(self.draw(scene))

    def draw(self, scene: Scene) -> np.ndarray:
        """The image the lens forms (room and person), before the sensor: no seeded draws."""
        camera = self.camera
        start = self.room_offset + camera.max_shift - camera.projection.shift(scene.head_yaw, camera.max_shift)
        frame = self.panorama[:, start:start + self.width].copy()
        self._draw_person(frame, scene)
        return frame

    def expose(self, frame: np.ndarray) -> np.ndarray:
        """This camera's sensor: exposure and vignetting, read noise, gamma, then JPEG (one seeded frame each)."""
        pattern, offsets = self.rng.integers(NOISE_PATTERNS), self.rng.integers(NOISE_PAD, size=2)
        dy, dx = (self._at(offset) for offset in offsets)
        noise = self.noise[pattern, dy:dy + self.height, dx:dx + self.width]
        exposed = cv2.add(cv2.multiply(frame, self.gain, dtype=cv2.CV_32F), noise, dtype=cv2.CV_8U)  # saturates
        grey = cv2.LUT(exposed, self.tone)
        _, jpeg = cv2.imencode(".jpg", grey, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        return cv2.imdecode(jpeg, cv2.IMREAD_GRAYSCALE)

    def _draw_person(self, frame: np.ndarray, scene: Scene) -> None:
        projection = self.camera.projection
        fig = projection.figure(scene, self.camera.body)
        if fig is None:
            return
        level = 0
        while level + 1 < MIP_LEVELS and PX_PER_M / 2 ** (level + 1) >= fig.scale:
            level += 1
        view = self.person[(fig.front > FACING_COS, scene.group if fig.face > FACING_COS else "hair")][level]
        s = fig.scale / (PX_PER_M / 2 ** level)
        sx = s * (abs(fig.front) + SIDE_WIDTH * math.sqrt(max(0.0, 1 - fig.front ** 2)))
        top = projection.horizon + fig.scale * (projection.height_m - self.camera.body.height_m)
        rows, cols = view.shape[:2]
        u = fig.u
        x0, x1 = max(0, math.floor(u - sx * cols / 2)), min(self.width, math.ceil(u + sx * cols / 2))
        y0, y1 = max(0, math.floor(top)), min(self.height, math.ceil(top + s * rows))
        if x0 >= x1 or y0 >= y1:
            return
        matrix = np.float32([[sx, 0, u + sx * (0.5 - cols / 2) - 0.5 - x0], [0, s, top + 0.5 * s - 0.5 - y0]])
        person = cv2.warpAffine(view, matrix, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        grey, alpha = cv2.split(person)
        weight = cv2.multiply(alpha, 1 / 255, dtype=cv2.CV_32F)
        frame[y0:y1, x0:x1] = cv2.blendLinear(grey, frame[y0:y1, x0:x1], weight, 1 - weight)
