"""The randomized camera style: the flat style's geometry under everything a camera should ignore.

What a real camera shows of the person stays as in the flat style, through the same
:class:`~sim_human.camera.Projection`: where they stand (bearing), how far (size), whether chest and
face are turned to the robot, and, new here, their expression (smile, frown with sad brows, straight
mouth), drawn only once the face is at least :data:`EXPRESSION_MIN_RADIUS_PX` in radius (within
about 7 m), as a QVGA camera resolves it. Everything else is drawn from the style's own seeded
stream, never the world's (``SimConfig.dr_*`` sets the ranges, ``dr_strength`` scales them):

- **per episode**: the room (wall and floor from procedural patterns or from the photos in
  :data:`TRAINING_PHOTOS`, wall distance, ceiling, skirting, up to ``dr_distractors`` objects,
  light falling off to one side), exposure, gamma and contrast, the camera's height, tilt and field
  of view, the person's height, build, skin, hair, clothes and their pattern, defocus blur, noise
  level and the strength of the 8x8-block compression loss;
- **per frame**: the sensor-noise patch (a shifted window of a noise bank), a brightness flicker and,
  on a ``dr_motion_blur`` share of frames, a horizontal motion smear.

Speed: the room is drawn (at half resolution), tone-mapped, blurred and compressed once per
episode; each frame copies its window with the noise added in the same pass, then draws the person
on the sharp room and re-blurs, re-compresses and noises only the person's box, exactly as the rest
(so nothing marks the box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import cv2
import numpy as np

from sim_human.camera import FACING_COS, Body, Camera, Face, Figure, Projection, layout_pixels
from sim_human.config import SimConfig
from sim_human.styles import Scene

TRAINING_PHOTOS = ("brick", "grass", "gravel", "moon", "page", "text", "clock", "cell")  # heldout uses others
EXPRESSION_MIN_RADIUS_PX = 5  # smaller faces (in a 320-wide frame) draw the same plain mouth whatever the emotion
BLOCK = 8  # compression block size (JPEG's)
ROOM_SCALE = 2  # the room is drawn at half the frame's resolution
COMPRESSION_LOSS = (0.2, 0.8)  # the fraction of a block's detail a compressed episode loses
NOISE_PAD = 64  # the noise bank is this much larger than a frame each way: 4,096 windows
NOISE_LEVELS = 4  # per-episode noise sigma: 1/4 .. 4/4 of the maximum
FLICKER_LEVELS = 5  # per-frame brightness offsets, evenly spaced over +- the flicker range
FRAME_DRAWS = 256  # per-frame draws are taken from the stream in blocks of this many
MOTION_SMEAR_PX = (3, 5)  # the horizontal smear of a frame taken while the camera moved
WALL_DISTANCE_M = (3.5, 9.0)
CEILING_M = (2.4, 3.2)
HAIR_STYLES = ("short", "long", "bald")
PATTERNS = ("plain", "hstripes", "vstripes", "checks")
_RAMP = np.arange(2048, dtype=np.float64)  # 0, 1, 2, ... for _stripe_parity (longer spans make their own)


@cache
def training_photos() -> tuple[np.ndarray, ...]:
    """The grey photos scikit-image installs with itself (read once; nothing is fetched)."""
    from skimage import data

    return tuple(np.ascontiguousarray(getattr(data, name)(), dtype=np.uint8) for name in TRAINING_PHOTOS)


def _pattern(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A procedural float32 texture with values around 0 (unit-ish contrast)."""
    kind = rng.integers(0, 5)
    if kind == 0:  # plain, with a faint unevenness
        base = cv2.resize(rng.random((4, 8), np.float32), (width, height), interpolation=cv2.INTER_LINEAR) * 0.3
    elif kind == 1:  # wallpaper stripes
        period = int(rng.integers(2, 20))
        base = ((np.arange(width) // period) % 2).astype(np.float32)[None, :].repeat(height, 0)
    elif kind == 2:  # tiles
        period = int(rng.integers(3, 24))
        rows, cols = np.arange(height)[:, None] // period, np.arange(width)[None, :] // period
        base = ((rows + cols) % 2).astype(np.float32)
    elif kind == 3:  # planks or shelves: bands of random shade
        period = int(rng.integers(3, 15))
        shades = rng.random(height // period + 1).astype(np.float32)
        base = shades[np.arange(height) // period][:, None].repeat(width, 1)
    else:  # soft blotches
        cells = int(rng.integers(3, 15))
        coarse = rng.random((height // cells + 2, width // cells + 2), np.float32)
        base = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_LINEAR)
    return base - base.mean()


def _photo(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A random crop of a training photo stretched over the surface, as float32 around 0."""
    photos = training_photos()
    photo = photos[rng.integers(0, len(photos))]
    side = rng.uniform(0.35, 1.0)
    crop_h, crop_w = max(8, int(photo.shape[0] * side)), max(8, int(photo.shape[1] * side))
    y, x = rng.integers(0, photo.shape[0] - crop_h + 1), rng.integers(0, photo.shape[1] - crop_w + 1)
    patch = cv2.resize(photo[y:y + crop_h, x:x + crop_w], (width, height), interpolation=cv2.INTER_LINEAR)
    patch = patch.astype(np.float32) / 255
    return patch - patch.mean()


def _surface(rng: np.random.Generator, height: int, width: int, photo_chance: float) -> np.ndarray:
    """A textured surface in grey levels: a photo or a pattern at a random mean and contrast."""
    texture = _photo(rng, height, width) if rng.random() < photo_chance else _pattern(rng, height, width)
    return rng.uniform(50, 215) + rng.uniform(20, 110) * texture


def _stripe_parity(start: int, stop: int, step: float) -> np.ndarray:
    """``(np.arange(start, stop) * step).astype(np.intp) & 1`` from a ramp made once (the same values: the
    integers convert to float64 exactly), as a pattern is drawn on most frames."""
    indices = _RAMP[start:stop] if stop <= len(_RAMP) else np.arange(start, stop, dtype=np.float64)
    return (indices * step).astype(np.intp) & 1


def box_size(sigma: float) -> int:
    """The odd box filter whose blur is nearest ``sigma`` (a k-box has variance (k^2 - 1) / 12); 1: none."""
    return 2 * int(round((math.sqrt(12 * sigma * sigma + 1) - 1) / 2)) + 1


def compress_blocks(image: np.ndarray, loss: float) -> np.ndarray:
    """JPEG-like loss: each 8x8 block keeps ``1 - loss`` of its detail around its mean; a partial last
    row or column of blocks is left as it is."""
    height, width = image.shape[0] // BLOCK * BLOCK, image.shape[1] // BLOCK * BLOCK
    whole = image[:height, :width]
    means = cv2.resize(whole, (width // BLOCK, height // BLOCK), interpolation=cv2.INTER_AREA)
    blocks = cv2.resize(means, (width, height), interpolation=cv2.INTER_NEAREST)
    cv2.addWeighted(whole, 1.0 - loss, blocks, loss, 0.0, dst=whole)
    return image


@dataclass(frozen=True)
class Look:
    """One episode's person: proportions and grey shades (already through the tone curve)."""

    body: Body
    skin: int
    hair: int
    hair_style: str
    hair_depth: float  # the hairline's depth below the crown, in head radii
    hair_length: float  # long hair below the head's centre, in head radii
    eyes: int
    mouth: int
    brows: int
    top: int
    top_second: int  # the pattern's other shade
    pattern: str
    pattern_m: float  # the pattern's period in metres
    shirt: int | None  # the shirt front seen from the front (None: a closed top)
    trousers: int


class RandomizedCamera:
    """Renders scenes with per-episode and per-frame randomization from its own seeded stream."""

    def __init__(self, config: SimConfig, camera: Camera) -> None:
        self.config = config
        self.base_body = camera.body  # the flat style's person, whom each episode's person varies
        self._scale = camera.projection.layout_scale  # the stream's pixel draws are in the layout's pixels
        layout = camera.projection.at_layout()
        self._layout_noise_shape = (layout.height + NOISE_PAD, layout.width + NOISE_PAD)
        training_photos()  # read now (about 0.5 s, once per process), not in some later episode
        self._restart(None)
        self.new_episode()

    # --- the Renderer protocol ---
    def seed(self, seed: int) -> None:
        """Restart the stream: the same seed gives the same episodes and frames."""
        self._restart(seed)

    def get_state(self) -> dict[str, Any]:
        """The seed (it made the noise field), the stream and the frame draws not yet used; what an
        episode drew is not kept: a checkpoint is taken between episodes, and the next reset draws anew."""
        return {"seed": self._seed, "rng": self.rng.bit_generator.state, "draws": self._draws,
                "frame_draws": self._frame_draws}

    def set_state(self, state: dict[str, Any]) -> None:
        self._restart(state["seed"])
        self.rng.bit_generator.state = state["rng"]
        self._draws, self._frame_draws = [list(draw) for draw in state["draws"]], int(state["frame_draws"])

    def new_episode(self) -> None:
        """Draw the episode: camera pose, light, room, person, artefact strengths."""
        cfg, rng, s = self.config, self.rng, self.config.dr_strength

        def jitter(spread: float) -> float:
            return rng.uniform(-1.0, 1.0) * s * spread

        self.projection = Projection(cfg.camera_width, cfg.camera_height, cfg.camera_hfov_deg + jitter(cfg.dr_hfov_deg),
                                     cfg.camera_height_m + jitter(cfg.dr_camera_height_m),
                                     math.radians(jitter(cfg.dr_camera_tilt_deg)))
        self.max_shift = self.projection.max_shift(cfg.robot_focus_yaw_deg + 2)
        self._noise_level = int(rng.integers(0, NOISE_LEVELS))
        self.lut = self._tone_curve(2.0 ** jitter(cfg.dr_exposure_stops), math.exp(jitter(cfg.dr_gamma)),
                                    1.0 + jitter(cfg.dr_contrast), self._pedestal(self._noise_level))
        self.blur = box_size(rng.uniform(0.0, 1.0) * s * cfg.dr_blur_px * self._scale)
        self.loss = rng.uniform(*COMPRESSION_LOSS) * s if rng.random() < cfg.dr_compression else 0.0
        self.sharp, self.background = self._room()
        self.look = self._look()
        self._pattern_shades = np.array((self.look.top, self.look.top_second), np.uint8)

    def render(self, scene: Scene) -> np.ndarray:
        """One (camera_height, camera_width) uint8 frame of ``scene``."""
        y, x, flicker, smear = self._next_frame_draw()
        if self._scale != 1.0:
            y, x, smear = (layout_pixels(value, self._scale) for value in (y, x, smear))
        start = self.max_shift - self.projection.shift(scene.head_yaw, self.max_shift)
        height, width = self.projection.height, self.projection.width
        window = self.background[:, start:start + width]
        noise = None if self._unit_noise is None else self._noise(self._noise_level, flicker)[y:y + height, x:x + width]
        # sensor noise comes last, so a smeared frame adds it after the smear; others add it with the copy
        frame = window.copy() if noise is None or smear else cv2.add(window, noise)
        figure = self.projection.figure(scene, self.look.body)
        if figure is not None:
            self._draw_box(frame, figure, scene.group, start, None if smear else noise)
        if smear:  # the camera moved during the exposure
            cv2.blur(frame, (smear, 1), dst=frame)
            if noise is not None:
                cv2.add(frame, noise, dst=frame)
        return frame

    # --- the stream ---
    def _restart(self, seed: int | None) -> None:
        cfg = self.config
        self._seed = seed
        self.rng = np.random.default_rng(seed)
        self._sigma_max = cfg.dr_strength * cfg.dr_noise_std
        self._flicker_max = cfg.dr_strength * cfg.dr_flicker * 128
        noisy = self._sigma_max > 0 or self._flicker_max > 0
        # the layout-sized field is drawn at every frame size, so the stream goes on the same
        self._unit_noise = self.rng.standard_normal(self._layout_noise_shape, np.float32) if noisy else None
        if noisy and self._scale != 1.0:  # per-pixel noise of this sensor, from a stream of its own
            pad = math.ceil(NOISE_PAD * self._scale)
            shape = (cfg.camera_height + pad, cfg.camera_width + pad)
            self._unit_noise = self.rng.spawn(1)[0].standard_normal(shape, np.float32)
        self._banks: dict[tuple[int, int], np.ndarray] = {}
        self._draws: list[list[int]] = []
        self._frame_draws = FRAME_DRAWS

    def _next_frame_draw(self) -> list[int]:
        """This frame's noise window (row, column), flicker level and motion smear (0: none), from
        blocks drawn as needed."""
        if self._frame_draws >= FRAME_DRAWS:
            offsets = self.rng.integers(0, NOISE_PAD + 1, (FRAME_DRAWS, 2))
            flicker = self.rng.integers(0, FLICKER_LEVELS, FRAME_DRAWS)
            smeared = self.rng.random(FRAME_DRAWS) < self.config.dr_strength * self.config.dr_motion_blur
            smear = np.where(smeared, self.rng.choice(MOTION_SMEAR_PX, FRAME_DRAWS), 0)
            self._draws = np.column_stack((offsets, flicker, smear)).tolist()
            self._frame_draws = 0
        self._frame_draws += 1
        return self._draws[self._frame_draws - 1]

    def _sigma(self, level: int) -> float:
        return self._sigma_max * (level + 1) / NOISE_LEVELS

    def _pedestal(self, level: int) -> int:
        """The black level under the noise: frames are toned this much darker and the noise bank, this
        much brighter, is added with one saturating add (a sensor's pedestal: blacks read slightly grey)."""
        return int(math.ceil(2 * self._sigma(level) + self._flicker_max))

    def _noise(self, level: int, flicker: int) -> np.ndarray:
        """Noise bank at ``level`` on its pedestal, with the brightness offset ``flicker``."""
        key = (level, flicker)
        if key not in self._banks:
            offset = self._flicker_max * (2 * flicker / (FLICKER_LEVELS - 1) - 1) + self._pedestal(level)
            field = np.rint(self._unit_noise * self._sigma(level) + offset)
            self._banks[key] = np.clip(field, 0, 255).astype(np.uint8)
        return self._banks[key]

    # --- per episode ---
    @staticmethod
    def _tone_curve(gain: float, gamma: float, contrast: float, pedestal: int) -> np.ndarray:
        """The sensor's response: exposure gain, gamma, contrast about mid grey, less the noise's
        pedestal, as a 256-entry LUT."""
        levels = np.arange(256, dtype=np.float64) / 255
        out = np.clip(levels * gain, 0.0, 1.0) ** gamma
        out = 0.5 + (out - 0.5) * contrast
        return np.clip(np.rint(out * 255) - pedestal, 0, 255).astype(np.uint8)

    def _room(self) -> tuple[np.ndarray, np.ndarray]:
        """The episode's room strip, toned: sharp (the person's box is re-processed from it) and finished.
        It is drawn at 1/ROOM_SCALE of the frame's resolution, which a camera's softness hides."""
        cfg, rng, proj = self.config, self.rng, self.projection
        full = (proj.height, -(-(proj.width + 2 * self.max_shift) // BLOCK) * BLOCK)
        layout = proj.at_layout()  # drawn at the layout's size, so any camera mode draws the same room
        layout_shift = layout.max_shift(cfg.robot_focus_yaw_deg + 2)
        height = layout.height // ROOM_SCALE
        width = -(-(layout.width + 2 * layout_shift) // BLOCK) * BLOCK // ROOM_SCALE
        horizon, focal = layout.horizon / ROOM_SCALE, layout.focal / ROOM_SCALE
        # scaled as a whole, then cut to the frame's strip (whose width rounds to 8 columns on its own)
        scaled_width = max(full[1], layout_pixels(width * ROOM_SCALE, self._scale))
        wall_m, ceiling_m = rng.uniform(*WALL_DISTANCE_M), rng.uniform(*CEILING_M)
        floor_row = int(min(max(horizon + focal * proj.height_m / wall_m, 1), height - 1))
        ceiling_row = int(min(max(horizon - focal * (ceiling_m - proj.height_m) / wall_m, 0), floor_row - 1))
        room = np.empty((height, width), np.float32)
        room[:ceiling_row] = rng.uniform(150, 250)
        room[ceiling_row:floor_row] = _surface(rng, floor_row - ceiling_row, width, cfg.dr_photo_textures)
        floor = _surface(rng, height - floor_row, width, cfg.dr_photo_textures)
        room[floor_row:] = floor * np.linspace(rng.uniform(0.7, 1.0), rng.uniform(1.0, 1.3), height - floor_row,
                                               dtype=np.float32)[:, None]
        if rng.random() < 0.5:  # skirting board
            room[max(ceiling_row, floor_row - int(rng.integers(1, 3))):floor_row] = rng.uniform(20, 240)
        for _ in range(int(rng.integers(0, cfg.dr_distractors + 1))):
            self._distractor(room, wall_m, horizon, focal)
        light = 1.0 + rng.uniform(-0.35, 0.35) * self.config.dr_strength * np.linspace(-1, 1, width, dtype=np.float32)
        room *= light[None, :]
        room = cv2.resize(np.clip(room, 0, 255).astype(np.uint8), (scaled_width, full[0]),
                          interpolation=cv2.INTER_LINEAR)[:, :full[1]]
        sharp = cv2.LUT(room, self.lut)
        return sharp, self._finish(sharp.copy())

    def _distractor(self, room: np.ndarray, wall_m: float, horizon: float, focal: float) -> None:
        """One object in the room: furniture, a picture or window on the wall, a lamp or plant, a door."""
        rng, camera_m = self.rng, self.projection.height_m
        kind = rng.integers(0, 5)
        depth = wall_m if kind in (1, 2) else rng.uniform(2.0, wall_m)
        px = focal / depth
        ground = horizon + px * camera_m

        def rows(bottom_m: float, top_m: float) -> tuple[int, int]:
            top, bottom = ground - px * top_m, ground - px * bottom_m
            return int(min(max(top, 0), room.shape[0])), int(min(max(bottom, 0), room.shape[0]))

        width = int(px * rng.uniform(0.3, 1.5))
        x = int(rng.integers(0, room.shape[1]))
        if kind == 0:  # furniture on the floor
            top, bottom = rows(0.0, rng.uniform(0.4, 1.2))
        elif kind == 1:  # a picture or poster on the wall
            centre, size = rng.uniform(1.2, 2.0), rng.uniform(0.3, 1.0)
            top, bottom = rows(centre - size / 2, centre + size / 2)
        elif kind == 2:  # a bright window
            top, bottom = rows(rng.uniform(0.8, 1.2), rng.uniform(1.8, 2.3))
        elif kind == 3:  # a lamp or plant: an upright ellipse on the floor
            tall = rng.uniform(0.5, 1.7)
            top, bottom = rows(0.0, tall)
            axes = (max(1, width // 3), max(1, (bottom - top) // 2))
            cv2.ellipse(room, (x, (top + bottom) // 2), axes, 0, 0, 360, float(rng.uniform(10, 240)), -1)
            return
        else:  # a door or pillar from floor to above head height
            top, bottom = rows(0.0, rng.uniform(2.0, 2.3))
        x_end = min(room.shape[1], x + width)
        if bottom - top < 2 or x_end - x < 2:
            return
        region = room[top:bottom, x:x_end]
        if kind == 2:
            region[:] = rng.uniform(215, 255)
        else:
            region[:] = _surface(self.rng, bottom - top, x_end - x, self.config.dr_photo_textures)

    def _finish(self, image: np.ndarray) -> np.ndarray:
        """Defocus and compression, in place where possible (noise comes per frame)."""
        if self.blur > 1:
            cv2.blur(image, (self.blur, self.blur), dst=image)
        if self.loss:
            image = compress_blocks(image, self.loss)
        return image

    def _look(self) -> Look:
        cfg, rng, s = self.config, self.rng, self.config.dr_strength
        height = self.base_body.height_m + rng.uniform(-1, 1) * s * cfg.dr_person_height_m
        body = self.base_body.scaled(height, 1.0 + rng.uniform(-1, 1) * s * cfg.dr_build)
        light = 2.0 ** (rng.uniform(-0.5, 0.5) * s)  # the person lit unlike the wall

        def tone(grey: float) -> int:
            return int(self.lut[min(255, max(0, int(grey * light)))])

        skin, hair, top = rng.uniform(45, 215), rng.uniform(15, 200), rng.uniform(15, 235)
        if abs(hair - skin) < 30:  # hair always stands out from the skin
            hair = skin - 60 if skin > 90 else skin + 60
        return Look(body=body, skin=tone(skin), hair=tone(hair),
                    hair_style=HAIR_STYLES[rng.integers(0, len(HAIR_STYLES))], hair_depth=rng.uniform(0.25, 0.5),
                    hair_length=rng.uniform(1.0, 2.2), eyes=tone(max(5.0, skin - rng.uniform(60, 120))),
                    mouth=tone(skin * rng.uniform(0.4, 0.65)), brows=tone(min(hair, skin * 0.6)), top=tone(top),
                    top_second=tone(top + (1 if rng.random() < 0.5 else -1) * rng.uniform(25, 80)),
                    pattern=PATTERNS[rng.integers(0, len(PATTERNS))], pattern_m=rng.uniform(0.04, 0.15),
                    shirt=tone(rng.uniform(15, 245)) if rng.random() < 0.5 else None,
                    trousers=tone(rng.uniform(15, 200)))

    # --- per frame: the person ---
    def _draw_box(self, frame: np.ndarray, fig: Figure, group: str, start: int, noise: np.ndarray | None) -> None:
        """Draw on the sharp room, blur and compress the person's box exactly as the room was, add the
        frame's ``noise`` there (the rest of the frame has it already) and paste it into the frame.
        The box (the person and long hair, inside the frame) is in room-strip columns, grown to whole
        8x8 blocks of the strip when compressed, and by the blur's reach for the blur to read."""
        reach, width = fig.radius * 1.25, frame.shape[1]
        x0 = max(int(min(fig.left_x, fig.head_c[0] - reach)) - 1, 0) + start
        x1 = min(int(max(fig.right_x, fig.head_c[0] + reach)) + 2, width) + start
        y0, y1 = max(fig.head_c[1] - fig.radius - 1, 0), min(fig.feet + 2, frame.shape[0])
        if x1 <= x0 or y1 <= y0:
            return
        if self.loss:
            x0, y0 = x0 // BLOCK * BLOCK, y0 // BLOCK * BLOCK
            x1, y1 = min(-(-x1 // BLOCK) * BLOCK, self.sharp.shape[1]), min(-(-y1 // BLOCK) * BLOCK, frame.shape[0])
        m = self.blur // 2  # how far the blur reads
        mx0, my0 = max(0, x0 - m), max(0, y0 - m)
        patch = self.sharp[my0:y1 + m, mx0:x1 + m].copy()
        self._draw_person(patch, fig.moved(start - mx0, -my0), group)
        if m:
            cv2.blur(patch, (self.blur, self.blur), dst=patch)
        patch = patch[y0 - my0:y1 - my0, x0 - mx0:x1 - mx0]
        if self.loss:
            patch = compress_blocks(patch, self.loss)
        f0, f1 = max(x0, start), min(x1, start + width)  # the box's columns inside this frame
        target, patch = frame[y0:y1, f0 - start:f1 - start], patch[:, f0 - x0:f1 - x0]
        if noise is None:
            target[:] = patch
        else:
            cv2.add(patch, noise[y0:y1, f0 - start:f1 - start], dst=target)

    def _draw_person(self, frame: np.ndarray, fig: Figure, group: str) -> None:
        look = self.look
        left_x, right_x, hip, shoulder = fig.left_x, fig.right_x, fig.hip, fig.shoulder
        cv2.rectangle(frame, (left_x, hip), (left_x + fig.leg_w, fig.feet), look.trousers, -1)
        cv2.rectangle(frame, (right_x - fig.leg_w, hip), (right_x, fig.feet), look.trousers, -1)
        cv2.rectangle(frame, (left_x, shoulder), (right_x, hip), look.top, -1)
        if look.pattern != "plain":
            self._pattern(frame, fig)
        if look.shirt is not None and fig.front > FACING_COS:
            inner = max(1, int(round(fig.half_w * 0.35 * fig.front)))
            middle = int(round(fig.u))
            cv2.rectangle(frame, (middle - inner, shoulder), (middle + inner, (shoulder + hip) // 2), look.shirt, -1)
        self._draw_head(frame, fig, group)

    def _pattern(self, frame: np.ndarray, fig: Figure) -> None:
        """Stripes or checks on the top, at their size in metres (finer than 2 pixels: plain)."""
        look = self.look
        step = 2 / (fig.scale * look.pattern_m)  # stripes per pixel, both shades
        if step * self._scale > 0.5:  # finer than 2 pixels of the layout's frame
            return
        y0, y1 = max(0, fig.shoulder), min(frame.shape[0], fig.hip + 1)
        x0, x1 = max(0, fig.left_x), min(frame.shape[1], fig.right_x + 1)
        if y1 <= y0 or x1 <= x0:
            return
        shades, pattern = self._pattern_shades, look.pattern
        rows, cols = (y0 - fig.shoulder, y1 - fig.shoulder), (x0 - fig.left_x, x1 - fig.left_x)  # pattern spans
        if pattern == "hstripes":  # each stripe pattern computes only the axis it varies along
            frame[y0:y1, x0:x1] = shades[_stripe_parity(*rows, step)][:, None]
        elif pattern == "vstripes":
            frame[y0:y1, x0:x1] = shades[_stripe_parity(*cols, step)]
        else:
            frame[y0:y1, x0:x1] = shades[_stripe_parity(*rows, step)[:, None] ^ _stripe_parity(*cols, step)]

    def _draw_head(self, frame: np.ndarray, fig: Figure, group: str) -> None:
        look, radius, centre = self.look, fig.radius, fig.head_c
        if look.hair_style == "long":  # hair behind the head, down to the shoulders
            cv2.rectangle(frame, (centre[0] - int(radius * 1.1), centre[1]),
                          (centre[0] + int(radius * 1.1), centre[1] + int(radius * look.hair_length)), look.hair, -1)
        if fig.face <= FACING_COS:  # the back of the head
            cv2.circle(frame, centre, radius, look.skin if look.hair_style == "bald" else look.hair, -1)
            return
        cv2.circle(frame, centre, radius, look.skin, -1)
        if look.hair_style != "bald":
            cv2.ellipse(frame, centre, (radius, max(1, int(radius * look.hair_depth))), 0, 180, 360, look.hair, -1)
        face = fig.face_layout()
        cv2.circle(frame, (face.x - face.eye_dx, face.eye_y), face.eye_r, look.eyes, -1)
        cv2.circle(frame, (face.x + face.eye_dx, face.eye_y), face.eye_r, look.eyes, -1)
        if radius < EXPRESSION_MIN_RADIUS_PX * self._scale:
            cv2.line(frame, (face.x - face.eye_dx, face.mouth_y), (face.x + face.eye_dx, face.mouth_y), look.mouth,
                     face.line)
            return
        self._draw_expression(frame, fig, face, group)

    def _draw_expression(self, frame: np.ndarray, fig: Figure, face: Face, group: str) -> None:
        """Mouth and brows of the emotion group: smile, frown with sad brows, or straight."""
        look, radius = self.look, fig.radius
        half = max(2, int(radius * 0.42 * fig.face))
        curve = max(1, int(round(radius * 0.2)))
        brow_y, brow_dx = face.eye_y - max(2, int(radius * 0.3)), max(1, int(face.eye_r * 1.6))
        slant = max(1, int(round(radius * 0.15))) if group == "negative" else 0
        for side in (-1, 1):  # sad brows rise towards the nose
            eye_x = face.x + side * face.eye_dx
            cv2.line(frame, (eye_x + side * brow_dx, brow_y), (eye_x - side * brow_dx, brow_y - slant), look.brows,
                     face.line)
        if group == "positive":  # corners up: the lower half of an ellipse
            cv2.ellipse(frame, (face.x, face.mouth_y - curve), (half, curve), 0, 0, 180, look.mouth, face.line + 1)
        elif group == "negative":  # corners down: the upper half
            cv2.ellipse(frame, (face.x, face.mouth_y + curve), (half, curve), 0, 180, 360, look.mouth, face.line + 1)
        else:
            cv2.line(frame, (face.x - half, face.mouth_y), (face.x + half, face.mouth_y), look.mouth, face.line + 1)
