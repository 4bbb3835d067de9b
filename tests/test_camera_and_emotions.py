"""The robot camera's frames (geometry, faces, head yaw) and the emotion labels, groupings and one-hot."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_human.camera import Camera
from sim_human.config import SimConfig
from sim_human.styles import Scene
from socialdqn_common.emotions import CLASS_NAMES, NO_FACE, group_label, majority_class, one_hot, override_group
from socialdqn_common.state import to_network_frame

ROBOT = (0.0, 0.0)
FACING = math.pi  # a person on the +x axis facing the robot at the origin
BEHIND = (-5.0, 0.0)  # behind the camera: not drawn


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera(SimConfig())


def render(camera: Camera, human_xy: tuple[float, float], human_yaw: float = FACING,
           head_yaw: float | None = None, robot_head_yaw: float = 0.0) -> np.ndarray:
    head = human_yaw if head_yaw is None else head_yaw
    return camera.render(Scene(robot_head_yaw, ROBOT, 0.0, human_xy, human_yaw, head, "neutral"))


def person_mask(camera: Camera, frame: np.ndarray, robot_head_yaw: float = 0.0) -> np.ndarray:
    """Pixels that differ from the empty room seen with the same head yaw."""
    mask = frame != render(camera, BEHIND, robot_head_yaw=robot_head_yaw)
    assert mask.any()
    return mask


def rows_and_cols(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]


# --- camera ------------------------------------------------------------------------------------


def test_frames_are_240x320_uint8_and_deterministic(camera: Camera) -> None:
    frame = render(camera, (3.0, 0.5), 2.0, 2.5)
    assert frame.shape == (240, 320) and frame.dtype == np.uint8
    assert np.array_equal(frame, render(camera, (3.0, 0.5), 2.0, 2.5))
    assert np.array_equal(frame, render(Camera(SimConfig()), (3.0, 0.5), 2.0, 2.5))


def test_horizontal_position_follows_the_bearing(camera: Camera) -> None:
    centre = camera.width / 2
    positions = {}
    for name, xy in {"left": (4.0, 1.0), "ahead": (4.0, 0.0), "right": (4.0, -1.0)}.items():
        _, cols = rows_and_cols(person_mask(camera, render(camera, xy)))
        positions[name] = cols.mean()
    assert positions["left"] < centre - 30 and positions["right"] > centre + 30
    assert abs(positions["ahead"] - centre) < 5


def test_apparent_height_shrinks_with_distance(camera: Camera) -> None:
    heights = []
    for d in (3.0, 4.5, 6.0, 9.0):
        rows, _ = rows_and_cols(person_mask(camera, render(camera, (d, 0.0))))
        heights.append(rows.max() - rows.min())
    assert heights == sorted(heights, reverse=True) and heights[0] > 1.8 * heights[2]


def head_pixels(camera: Camera, frame: np.ndarray) -> np.ndarray:
    """Person pixels in the top 10 % of the person's rows (the head)."""
    mask = person_mask(camera, frame)
    rows, _ = rows_and_cols(mask)
    top = rows.min() + max(2, int(0.1 * (rows.max() - rows.min())))
    return frame[: top + 1][mask[: top + 1]]


def test_a_face_turned_to_the_camera_is_bright_and_the_back_of_the_head_is_not(camera: Camera) -> None:
    facing = head_pixels(camera, render(camera, (3.0, 0.0), FACING))
    back = head_pixels(camera, render(camera, (3.0, 0.0), 0.0))
    assert (facing >= 170).mean() > 0.3
    assert (back >= 170).sum() == 0 and back.max() < 100
    # The head alone turned away hides the face too.
    turned = head_pixels(camera, render(camera, (3.0, 0.0), FACING, head_yaw=0.0))
    assert (turned >= 170).sum() == 0


def exact_shifts(a: np.ndarray, b: np.ndarray, limit: int) -> list[int]:
    """Every signed horizontal shift s in [-limit, limit] with a[:, x] == b[:, x - s] wherever both exist."""
    width = a.shape[1]
    return [s for s in range(-limit, limit + 1)
            if np.array_equal(a[:, max(s, 0):width + min(s, 0)], b[:, max(-s, 0):width - max(s, 0)])]


@pytest.mark.parametrize("yaw_deg", [-15.0, 8.0, 20.0])
def test_robot_head_yaw_shifts_the_background(camera: Camera, yaw_deg: float) -> None:
    yaw = math.radians(yaw_deg)
    straight = render(camera, BEHIND)
    turned = render(camera, BEHIND, robot_head_yaw=yaw)
    assert not np.array_equal(straight, turned)
    # Turning left (positive yaw) moves the room to the right in the image, by focal * yaw pixels.
    shifts = exact_shifts(turned, straight, limit=150)
    assert len(shifts) == 1 and abs(shifts[0] - camera.focal * yaw) <= 1.0


def test_to_network_frame_is_198x198(camera: Camera) -> None:
    frame = render(camera, (4.0, 0.0))
    small = to_network_frame(frame)
    assert small.shape == (198, 198) and small.dtype == np.uint8
    assert to_network_frame(frame, 84).shape == (84, 84)


def test_to_network_frame_squeezes_both_axes_bilinearly() -> None:
    """Quadrants of 0/50/100/150 in 240x320: output pixel (i, j) samples row (i + 0.5) * 240/198 - 0.5 and
    column (j + 0.5) * 320/198 - 0.5, so rows 0-98 fall on 0-118.9 and 99-197 on 120.1-239, and columns
    0-98 on 0-158.7 and 99-197 on 160.3-319: four 99x99 quadrants with no blended pixel."""
    frame = np.zeros((240, 320), np.uint8)
    frame[120:, :] += 100
    frame[:, 160:] += 50
    small = to_network_frame(frame)
    expected = np.zeros((198, 198), np.uint8)
    expected[99:, :] += 100
    expected[:, 99:] += 50
    np.testing.assert_array_equal(small, expected)


def test_to_network_frame_writes_into_a_frame_of_a_state_and_refuses_an_unfit_out() -> None:
    """The simulator resizes straight into its state array; an ``out`` OpenCV would replace is refused."""
    frame = np.zeros((240, 320), np.uint8)
    frame[120:, :] = 100  # the bottom half: rows 99-197 of the result (the quadrant test above)
    state = np.full((3, 198, 198), 7, np.uint8)
    returned = to_network_frame(frame, out=state[1])
    assert np.shares_memory(returned, state)
    assert (state[1, :99] == 0).all() and (state[1, 99:] == 100).all()
    assert (state[0] == 7).all() and (state[2] == 7).all()  # its neighbours untouched
    strided = np.zeros((198, 396), np.uint8)[:, ::2]
    for unfit in (np.zeros((198, 197), np.uint8), np.zeros((198, 198), np.float32), strided):
        with pytest.raises(ValueError, match="C-contiguous"):
            to_network_frame(frame, out=unfit)


# --- emotions ----------------------------------------------------------------------------------


def test_majority_class_takes_the_most_frequent_label() -> None:
    labels = ["neutral", "enjoyment", "enjoyment", "no_face", "enjoyment", "sadness", "neutral", "no_face"]
    assert majority_class(labels, 4) == CLASS_NAMES[4].index("positive")
    assert majority_class([NO_FACE] * 5 + ["sadness"] * 3, 4) == 0


def test_majority_tie_goes_to_the_first_seen_class() -> None:
    assert majority_class(["sadness", "neutral", "neutral", "sadness"], 4) == CLASS_NAMES[4].index("negative")
    assert majority_class(["neutral", "sadness", "sadness", "neutral"], 4) == CLASS_NAMES[4].index("neutral")
    assert majority_class([NO_FACE, "anger", "anger", NO_FACE], 4) == 0


def test_unknown_labels_are_dropped_and_nothing_is_no_face() -> None:
    assert majority_class(["banana", "banana", "banana", "sadness"], 4) == CLASS_NAMES[4].index("negative")
    assert majority_class([], 4) == 0
    assert majority_class(["banana", ""], 8) == 0
    assert group_label("banana") is None
    assert group_label("  Enjoyment ") == "positive"  # case and whitespace are ignored


@pytest.mark.parametrize(
    "label, two, four, eight",
    [
        (NO_FACE, NO_FACE, NO_FACE, NO_FACE),
        ("neutral", "face", "neutral", "neutral"),
        ("enjoyment", "face", "positive", "happiness"),
        ("surprise", "face", "positive", "surprise"),
        ("anger", "face", "negative", "anger"),
        ("disgust", "face", "negative", "disgust"),
        ("fear", "face", "negative", "fear"),
        ("sadness", "face", "negative", "sadness"),
    ],
)
def test_groupings_for_2_4_and_8_classes(label: str, two: str, four: str, eight: str) -> None:
    assert (group_label(label, 2), group_label(label, 4), group_label(label, 8)) == (two, four, eight)
    for n, name in ((2, two), (4, four), (8, eight)):
        assert majority_class([label], n) == CLASS_NAMES[n].index(name)


def test_class_names_start_with_no_face() -> None:
    assert CLASS_NAMES[2] == (NO_FACE, "face")
    assert CLASS_NAMES[4] == (NO_FACE, "neutral", "positive", "negative")
    assert len(CLASS_NAMES[8]) == 8 and CLASS_NAMES[8][0] == NO_FACE


@pytest.mark.parametrize("n", [2, 4, 8])
def test_one_hot(n: int) -> None:
    for index in range(n):
        vector = one_hot(index, n)
        assert vector.dtype == np.float32 and vector.shape == (n,)
        assert vector[index] == 1.0 and vector.sum() == 1.0


@pytest.mark.parametrize(
    "name, group",
    [("positive", "positive"), ("enjoyment", "positive"), ("sadness", "negative"), ("anger", "neutral"),
     ("fear", "neutral"), ("surprise", "neutral"), ("Neutral", "neutral")],
)
def test_emotion_override_maps_ekman_names_like_the_simulator(name: str, group: str) -> None:
    """SimDRLSR's override: Ekman names outside enjoyment/sadness fall back to the neutral group."""
    assert override_group(name) == group


def test_unknown_emotion_override_is_refused() -> None:
    with pytest.raises(ValueError, match="emotion_override"):
        SimConfig(emotion_override="happyish")


def test_a_vga_frame_is_averaged_to_the_training_size_before_the_network_resize() -> None:
    """The robot's 640x480 frame gives the network what the simulator's 320x240 frame of the same view does."""
    from socialdqn_common.state import to_network_frame

    qvga = np.random.default_rng(4).integers(0, 256, (240, 320), dtype=np.uint8)
    vga = np.repeat(np.repeat(qvga, 2, axis=0), 2, axis=1)  # each QVGA pixel as a 2x2 block
    np.testing.assert_array_equal(to_network_frame(vga), to_network_frame(qvga))


def test_the_simulator_captures_frames_as_the_state_spec_says() -> None:
    """SimDRLSR's capture interval (its parameters.json) is the spacing the agent node builds states with."""
    from sim_human.config import SimConfig
    from socialdqn_common.state import FRAME_INTERVAL_S

    assert SimConfig().frame_interval_s == FRAME_INTERVAL_S == 1.0
