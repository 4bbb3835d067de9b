"""The held-out camera style: the flat style's geometry in another room, people and camera.

Geometry is hand-computed from Pepper's camera: focal = 160 / tan(56.3 deg / 2) = 299.03 px, the
lens 1.15 m high on row 120, so a person d m ahead is 299.03 / d px per metre, their head top
(1.7 m) on row 120 - 0.55 * 299.03 / d and their feet's lower edge on row 120 + 1.15 * 299.03 / d.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from sim_human.camera import Camera
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.heldout import PEOPLE, ROOM_PHOTOS, HeldoutCamera, warp_mouth
from sim_human.live import LiveSim
from sim_human.styles import Scene

FACING = math.pi  # a person on the +x side facing the robot at the origin
NOBODY = Scene(0.0, (0.0, 0.0), 0.0, (-2.0, 0.0), 0.0, 0.0, "neutral")  # behind the camera: not drawn


@pytest.fixture(scope="module")
def flat() -> Camera:
    return Camera(SimConfig())


@pytest.fixture(scope="module")
def heldout(flat: Camera) -> HeldoutCamera:
    return HeldoutCamera(SimConfig(camera_style="heldout"), flat)


def scene(xy: tuple[float, float], yaw: float = FACING, group: str = "neutral", head: float | None = None) -> Scene:
    return Scene(0.0, (0.0, 0.0), 0.0, xy, yaw, yaw if head is None else head, group)


def person_mask(camera: Camera | HeldoutCamera, view: Scene) -> np.ndarray:
    """Pixels the person changes: the clean image (no sensor) against the same view without them."""
    draw = camera.draw if isinstance(camera, HeldoutCamera) else camera.render
    return draw(view) != draw(NOBODY)


def legs_centre(mask: np.ndarray, row: int) -> float:
    """Midpoint of the person's extent in one row (edge coordinates: pixel c spans [c, c + 1))."""
    columns = np.nonzero(mask[row])[0]
    return (columns.min() + columns.max() + 1) / 2


@pytest.mark.parametrize("person", range(len(PEOPLE)))
@pytest.mark.parametrize("xy, u, top, feet", [
    ((4.0, 1.0), 85.24, 78.88, 205.97),  # 74.76 px/m, 1 m to the left: u = 160 - 74.76
    ((8.0, -1.0), 197.38, 99.44, 162.98),  # 37.38 px/m, 1 m to the right
    ((2.5, 0.0), 160.0, 54.21, 240.0),  # 119.61 px/m: the feet (257.55) below the frame
])
def test_the_person_stands_at_the_flat_bearing_with_the_height_the_distance_gives(
        heldout: HeldoutCamera, flat: Camera, person: int, xy: tuple[float, float], u: float, top: float,
        feet: float) -> None:
    heldout.person = heldout.people[person]
    mask = person_mask(heldout, scene(xy))
    rows = np.nonzero(mask.any(axis=1))[0]
    assert abs(rows.min() - top) <= 1.0 and abs(rows.max() + 1 - feet) <= 1.0
    knee = int(120 + 299.03 / xy[0] * (1.15 - 0.3))  # the legs, centred on where the person stands
    assert legs_centre(mask, knee) == pytest.approx(u, abs=1.0)
    assert legs_centre(mask, knee) == pytest.approx(legs_centre(person_mask(flat, scene(xy)), knee), abs=1.5)


@pytest.mark.parametrize("person", range(len(PEOPLE)))
def test_side_on_the_person_is_narrower(heldout: HeldoutCamera, person: int) -> None:
    """The legs span 0.33 m (two of 0.14 m, 0.05 m apart): 24.7 px at 4 m frontal, 0.55 of that side-on."""
    heldout.person = heldout.people[person]
    knee = int(120 + 74.76 * 0.85)
    front = np.count_nonzero(person_mask(heldout, scene((4.0, 0.0)))[knee])
    side = np.count_nonzero(person_mask(heldout, scene((4.0, 0.0), yaw=math.pi / 2))[knee])
    assert front == pytest.approx(24.7, abs=1.5)
    assert side / front == pytest.approx(0.55, abs=0.08)


@pytest.mark.parametrize("person", range(len(PEOPLE)))
def test_front_and_back_views_differ_and_the_back_is_darker(heldout: HeldoutCamera, person: int) -> None:
    heldout.person = heldout.people[person]
    front_view, back_view = scene((2.0, 0.0)), scene((2.0, 0.0), yaw=0.0)
    front, back = heldout.draw(front_view).astype(float), heldout.draw(back_view).astype(float)
    front_mask, back_mask = person_mask(heldout, front_view), person_mask(heldout, back_view)
    assert np.mean(front[front_mask | back_mask] != back[front_mask | back_mask]) > 0.5
    assert back[back_mask].mean() < 0.8 * front[front_mask].mean()  # shaded to 0.55, hair over the face


@pytest.mark.parametrize("person", range(len(PEOPLE)))
def test_emotion_groups_differ_at_close_range_in_the_face_only(heldout: HeldoutCamera, person: int) -> None:
    """At 1.6 m (186.9 px/m) the head spans rows 17-58; the groups change pixels there and nowhere else."""
    heldout.person = heldout.people[person]
    frames = {group: heldout.draw(scene((1.6, 0.0), group=group)) for group in ("neutral", "positive", "negative")}
    for a, b in (("neutral", "positive"), ("neutral", "negative"), ("positive", "negative")):
        rows = np.nonzero((frames[a] != frames[b]).any(axis=1))[0]
        assert np.count_nonzero(frames[a] != frames[b]) >= 10, (a, b)
        assert rows.min() >= 17 and rows.max() <= 17 + 0.25 * 186.9, (a, b)


def test_a_face_turned_away_shows_no_expression(heldout: HeldoutCamera) -> None:
    away = math.pi + 2.0  # head 115 deg from the camera: hair, whatever the group
    assert np.array_equal(heldout.draw(scene((1.6, 0.0), group="positive", head=away)),
                          heldout.draw(scene((1.6, 0.0), group="negative", head=away)))


@pytest.mark.parametrize("lift, expected_y", [(6.0, 30 - 5.42), (-6.0, 30 + 5.42)])
def test_warp_mouth_moves_a_corner_by_the_fixed_point(lift: float, expected_y: float) -> None:
    """Lift 6 px, sigma 12 px: s = 6 exp(-s^2 / 288) -> 6, 5.295, 5.444, 5.413, 5.419 (s = 5.42)."""
    image = np.full((61, 61), 255.0, np.float32)
    image[29:32, 29:32] = 0.0  # a dark 3x3 dot centred on (30, 30)
    warped = warp_mouth(image, ((30, 30),), lift, 12.0)
    darkness = 255.0 - warped
    ys, xs = np.mgrid[0:61, 0:61]
    assert (darkness * ys).sum() / darkness.sum() == pytest.approx(expected_y, abs=0.2)
    assert (darkness * xs).sum() / darkness.sum() == pytest.approx(30.0, abs=0.05)


def test_the_same_seed_gives_the_same_frames(flat: Camera) -> None:
    def frames(seed: int) -> list[np.ndarray]:
        camera = HeldoutCamera(SimConfig(), flat)
        camera.seed(seed)  # as SocialEnv.reset(seed=...) does, then a new episode
        camera.new_episode()
        shots = [camera.render(scene((3.0, 0.5))) for _ in range(3)]
        camera.new_episode()
        return [*shots, camera.render(scene((3.0, 0.5)))]

    first, again, other = frames(5), frames(5), frames(6)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not np.array_equal(first[0], first[1])  # the sensor's noise changes every frame
    assert not any(np.array_equal(a, b) for a, b in zip(first, other, strict=True))
    assert first[0].shape == (240, 320) and first[0].dtype == np.uint8


def test_the_world_runs_exactly_as_in_the_flat_style() -> None:
    """The same seed and actions over an episode end (25 steps) and a reset: same rewards, events, labels."""
    envs = [SocialEnv(SimConfig(camera_style=style)) for style in ("flat", "heldout")]
    observations = [env.reset(seed=4)[0] for env in envs]
    actions = [0, 1, 2, 3, 3, 1, 2, 0] * 4
    for step, action in enumerate(actions):
        assert np.array_equal(observations[0]["emotion"], observations[1]["emotion"]), step
        assert np.abs(observations[0]["frames"].astype(int) - observations[1]["frames"]).mean() > 20  # drawn apart
        (obs_f, *rest_f), (obs_h, *rest_h) = [env.step(action) for env in envs]
        assert rest_f == rest_h, step
        assert envs[0].human.xy == envs[1].human.xy
        observations = [env.reset()[0] for env in envs] if rest_f[1] or rest_f[2] else [obs_f, obs_h]
    assert len(actions) > envs[0].config.max_steps


def test_the_live_simulator_renders_the_held_out_style() -> None:
    """LiveSim takes the style from its SimConfig: held-out frames, reproducible, the flat world's truth
    (which names the style that drew it)."""
    def frames(style: str) -> list[tuple]:
        sim = LiveSim(SimConfig(camera_style=style), camera_rate_hz=10.0, seed=3)
        outputs = [sim.tick() for _ in range(30)]
        return [(out.frame, out.truth) for out in outputs if out.frame is not None]

    heldout, again, flat = frames("heldout"), frames("heldout"), frames("flat")
    assert len(heldout) == 30
    assert all(np.array_equal(a[0], b[0]) and a[1] == b[1] for a, b in zip(heldout, again, strict=True))
    assert {truth.camera_style for _, truth in heldout} == {"heldout"}
    assert [replace(truth, camera_style="flat") for _, truth in heldout] == [truth for _, truth in flat]
    assert all(np.abs(h.astype(int) - f).mean() > 20 for (h, _), (f, _) in zip(heldout, flat, strict=True))


def test_no_photo_of_the_held_out_style_is_a_training_texture() -> None:
    from sim_human.randomized import TRAINING_PHOTOS

    assert set(ROOM_PHOTOS) == {"coffee", "chelsea", "rocket", "coins", "hubble_deep_field", "immunohistochemistry",
                                "horse", "retina"}
    assert {person.name for person in PEOPLE} == {"astronaut", "camera"}
    assert set(TRAINING_PHOTOS).isdisjoint({*ROOM_PHOTOS, "astronaut", "camera"})
