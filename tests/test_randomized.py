"""The randomized camera style: seeded variation around the shared projection, legible expressions
up close, the world untouched; and the flat style pinned to its pixels from before the projection
was shared."""

from __future__ import annotations

import hashlib
import math

import cv2
import numpy as np
import pytest
from sim_human import heldout
from sim_human.camera import Camera
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.randomized import TRAINING_PHOTOS, RandomizedCamera, training_photos
from sim_human.styles import Scene

ROBOT = (0.0, 0.0)

# sha256 (first 16 hex digits) of flat frames rendered by camera.py at commit 29538ea, before the
# projection was shared with the other styles: the refactor must not move a single pixel.
FLAT_PINS = [
    (Scene(0.0, ROBOT, 0.0, (1.2, 0.1), math.pi, math.pi, "neutral"), "bf4b8de4eee851cb"),
    (Scene(0.2, ROBOT, 0.0, (3.0, 0.8), 2.5, 2.9, "positive"), "370c632a31bf215e"),
    (Scene(-0.3, ROBOT, 0.0, (6.0, -1.5), math.pi / 2, 1.2, "negative"), "526e03e71b87dc54"),
    (Scene(0.1, (0.5, -0.2), 0.4, (9.0, 2.0), 0.3, 0.3, "neutral"), "62631ae64bea2ed2"),
    (Scene(0.0, ROBOT, 0.0, (-5.0, 0.0), 0.0, 0.0, "neutral"), "2dfc0bd804ba88ac"),
]


@pytest.mark.parametrize(("scene", "digest"), FLAT_PINS)
def test_the_flat_style_is_pixel_identical_to_before_the_shared_projection(scene: Scene, digest: str) -> None:
    frame = Camera(SimConfig()).render(scene)
    assert hashlib.sha256(frame.tobytes()).hexdigest()[:16] == digest


# --- the randomized style ------------------------------------------------------------------------

QUIET = {"dr_noise_std": 0.0, "dr_flicker": 0.0, "dr_blur_px": 0.0, "dr_compression": 0.0}  # drawn shapes exact
EMPTY = Scene(0.0, ROBOT, 0.0, (-5.0, 0.0), 0.0, 0.0, "neutral")  # the person behind the camera: the room only


def randomized(**fields: float) -> RandomizedCamera:
    config = SimConfig(camera_style="randomized", **fields)
    return RandomizedCamera(config, Camera(config))


def facing(xy: tuple[float, float], group: str, head_yaw: float = 0.0) -> Scene:
    """The person at ``xy`` with chest and face turned to the robot at the origin."""
    to_robot = math.atan2(-xy[1], -xy[0])
    return Scene(head_yaw, ROBOT, 0.0, xy, to_robot, to_robot, group)


def episode_frames(renderer: RandomizedCamera, seed: int, scenes: list[Scene]) -> list[np.ndarray]:
    renderer.seed(seed)
    renderer.new_episode()
    return [renderer.render(scene) for scene in scenes]


def run_env(style: str, actions: list[int], seed: int = 11) -> tuple[SocialEnv, list, list]:
    env = SocialEnv(SimConfig(camera_style=style))
    obs, info = env.reset(seed=seed)
    observations, outcomes = [obs], [info]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        outcomes.append((reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            observations.append(obs)
            outcomes.append(info)
    return env, observations, outcomes


ACTIONS = [0, 1, 3, 2, 3, 1, 0, 3, 3, 2, 1, 3] * 3


def test_the_same_seed_draws_the_same_frames_and_another_seed_others() -> None:
    scenes = [facing((2.0, 0.3), "positive"), facing((4.0, -0.5), "neutral", 0.2), EMPTY]
    first = episode_frames(randomized(), 5, scenes)
    again = episode_frames(randomized(), 5, scenes)
    other = episode_frames(randomized(), 6, scenes)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert all(np.mean(a != b) > 0.5 for a, b in zip(first, other, strict=True))


def test_seeded_environments_render_identical_observations() -> None:
    _, first, _ = run_env("randomized", ACTIONS[:10])
    _, again, _ = run_env("randomized", ACTIONS[:10])
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a["frames"], b["frames"]) and np.array_equal(a["emotion"], b["emotion"])


def test_episodes_differ_in_room_and_frames_differ_in_noise() -> None:
    renderer = randomized()
    renderer.seed(3)
    rooms = []
    for _ in range(4):
        renderer.new_episode()
        rooms.append(renderer.render(EMPTY))
    for index, room in enumerate(rooms):
        for other in rooms[index + 1:]:
            assert np.mean(np.abs(room.astype(int) - other)) > 10  # another room, not just other noise
    renderer.new_episode()
    one, two = renderer.render(EMPTY), renderer.render(EMPTY)
    assert 0 < np.mean(np.abs(one.astype(int) - two)) < 10  # the same room, a new noise patch and flicker


def test_the_world_runs_identically_in_both_styles_and_only_the_pixels_differ() -> None:
    flat_env, flat_obs, flat_out = run_env("flat", ACTIONS)
    rand_env, rand_obs, rand_out = run_env("randomized", ACTIONS)
    assert flat_env.rng.getstate() == rand_env.rng.getstate()
    for a, b in zip(flat_out, rand_out, strict=True):
        assert a == b  # rewards, terminations and infos (frame labels, distances, groups, times)
    for a, b in zip(flat_obs, rand_obs, strict=True):
        assert np.array_equal(a["emotion"], b["emotion"])
        assert not np.array_equal(a["frames"], b["frames"])


def test_rendering_never_draws_from_the_world_stream() -> None:
    env = SocialEnv(SimConfig(camera_style="randomized"))
    env.reset(seed=2)
    state = env.rng.getstate()
    env.renderer.seed(9)
    env.renderer.new_episode()
    for _ in range(300):  # more than one block of per-frame draws
        env.render_frame()
    assert env.rng.getstate() == state


def test_at_nominal_strength_the_person_stands_where_the_shared_projection_puts_them() -> None:
    """dr_strength 0: Pepper's nominal camera (1.15 m, 56.3 deg) and a 1.7 m person 3 m ahead, 0.8 m left.
    By hand: focal = 160 / tan(28.15 deg) = 299.0 px; centre column 160 - 299.0 * 0.8 / 3 = 80.3;
    torso half-width 299.0 * 0.225 / 3 = 22.4 -> columns 58..103; feet at row 120 + 299.0 * 1.15 / 3 = 234.6."""
    renderer = randomized(dr_strength=0.0)
    room, person = episode_frames(renderer, 4, [EMPTY, facing((3.0, 0.8), "neutral")])
    rows, cols = np.nonzero(person != room)
    torso = cols[rows > 150]  # below the shoulders: torso and legs only
    assert abs(torso.min() - 58) <= 1 and abs(torso.max() - 103) <= 1
    assert rows.max() == 235


def test_camera_and_person_vary_within_the_configured_ranges() -> None:
    renderer = randomized()
    renderer.seed(0)
    heights, hfovs, tilts, people = [], [], [], []
    for _ in range(60):
        renderer.new_episode()
        projection = renderer.projection
        heights.append(projection.height_m)
        hfovs.append(math.degrees(2 * projection.half_fov))
        tilts.append(math.degrees(math.atan((projection.horizon - projection.cy) / projection.focal)))
        people.append(renderer.look.body.height_m)
    for values, low, high in ((heights, 1.10, 1.20), (hfovs, 54.8, 57.8), (tilts, -3.0, 3.0), (people, 1.55, 1.85)):
        assert low <= min(values) and max(values) <= high
        assert max(values) - min(values) > 0.6 * (high - low)  # spread over the range, not stuck at one value


def mouth_rows(frame: np.ndarray, renderer: RandomizedCamera, scene: Scene) -> tuple[float, float]:
    """Mean row of the mouth's pixels at its middle and at its corners, below the eyes."""
    figure = renderer.projection.figure(scene, renderer.look.body)
    face = figure.face_layout()
    top, bottom = face.eye_y + face.eye_r + 1, figure.head_c[1] + figure.radius
    half = int(figure.radius * 0.42)
    region = frame[top:bottom, face.x - half:face.x + half + 1] == renderer.look.mouth
    rows = np.arange(top, bottom)[:, None].repeat(region.shape[1], 1)
    middle = rows[:, half - 1:half + 2][region[:, half - 1:half + 2]]
    corners = rows[:, [0, 1, -2, -1]][region[:, [0, 1, -2, -1]]]
    return middle.mean(), corners.mean()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_close_face_smiles_frowns_or_stays_straight_with_its_group(seed: int) -> None:
    renderer = randomized(**QUIET)
    shapes = {}
    for group in ("positive", "negative", "neutral"):
        scene = facing((1.6, 0.0), group, head_yaw=0.0)
        (frame,) = episode_frames(renderer, seed, [scene])
        shapes[group] = mouth_rows(frame, renderer, scene)
    assert renderer.projection.figure(facing((1.6, 0.0), "neutral"), renderer.look.body).radius >= 15
    middle, corners = shapes["positive"]
    assert corners < middle - 1  # image rows grow downwards: a smile's corners sit higher
    middle, corners = shapes["negative"]
    assert corners > middle + 1
    middle, corners = shapes["neutral"]
    assert abs(corners - middle) < 0.5


def test_expressions_change_pixels_up_close_but_not_at_ten_metres() -> None:
    renderer = randomized()  # everything on: noise, blur, compression where drawn
    for distance, legible in ((1.6, True), (10.0, False)):
        frames = {group: episode_frames(renderer, 8, [facing((distance, 0.0), group)])[0]
                  for group in ("positive", "negative", "neutral")}
        differ = [not np.array_equal(frames["neutral"], frames[group]) for group in ("positive", "negative")]
        assert differ == [legible, legible], distance


@pytest.mark.parametrize(("field", "value", "bounds"), [
    ("dr_strength", 1.5, "[0.0, 1.0]"), ("dr_noise_std", -1.0, "[0.0, 30.0]"), ("dr_distractors", 13, "[0, 12]"),
    ("dr_camera_tilt_deg", 20.0, "[0.0, 15.0]"), ("dr_compression", 1.2, "[0.0, 1.0]"),
])
def test_out_of_range_randomization_is_refused_with_its_range(field: str, value: float, bounds: str) -> None:
    with pytest.raises(ValueError, match=rf"{field} must be in \{bounds[:-1]}\], not {value}"):
        SimConfig(**{field: value})


def test_a_badly_typed_randomization_value_is_refused() -> None:
    with pytest.raises(ValueError, match=r"simulator.dr_distractors must be int, not 2.5"):
        SimConfig.from_dict({"dr_distractors": 2.5})


def test_the_person_changes_only_pixels_their_own_blur_and_blocks_reach() -> None:
    """Blur and block loss are redone on the person's box each frame exactly as the room was done once
    per episode, so nothing outside the person's reach marks where the box was."""
    renderer = randomized(dr_noise_std=0.0, dr_flicker=0.0, dr_motion_blur=0.0, dr_blur_px=3.0, dr_compression=1.0)
    renderer.seed(12)
    checked = 0
    for _ in range(6):
        renderer.new_episode()
        for head_yaw in (-0.3, 0.07):
            scene = facing((2.5, 0.3), "positive", head_yaw)
            room = Scene(head_yaw, ROBOT, 0.0, (-5.0, 0.0), 0.0, 0.0, "neutral")  # the same view, nobody in it
            changed = renderer.render(scene) != renderer.render(room)
            figure = renderer.projection.figure(scene, renderer.look.body)
            on_black, on_white = np.zeros_like(changed, np.uint8), np.full(changed.shape, 255, np.uint8)
            renderer._draw_person(on_black, figure, "positive")
            renderer._draw_person(on_white, figure, "positive")
            silhouette = ((on_black != 0) | (on_white != 255)).astype(np.uint8)
            reach = cv2.dilate(silhouette, np.ones((renderer.blur, renderer.blur), np.uint8)).astype(bool)
            if renderer.loss:  # every 8x8 block of the room strip the blur reaches
                start = renderer.max_shift - renderer.projection.shift(head_yaw, renderer.max_shift)
                block_rows = np.arange(changed.shape[0]) // 8
                block_cols = (np.arange(changed.shape[1]) + start) // 8
                touched = np.zeros((block_rows[-1] + 1, block_cols[-1] + 1), bool)
                touched[block_rows[:, None].repeat(changed.shape[1], 1)[reach],
                        block_cols[None, :].repeat(changed.shape[0], 0)[reach]] = True
                reach = touched[block_rows[:, None], block_cols[None, :]]
            assert changed.any() and not (changed & ~reach).any()
            checked += bool(renderer.loss) + (renderer.blur > 1)
    assert checked >= 4  # both kinds of processing were exercised


def test_training_textures_share_no_photograph_with_the_held_out_style() -> None:
    held_out = set(heldout.ROOM_PHOTOS) | {person.name for person in heldout.PEOPLE}
    assert len(TRAINING_PHOTOS) == len(training_photos()) and not held_out & set(TRAINING_PHOTOS)
