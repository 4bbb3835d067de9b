"""Face labels that follow the robot detector's measured recall (SimConfig.face_labels: recall).

On the robot a face exists only when the Haar detector finds it; a simulator that labels every face
within 12 m teaches the policy a signal the robot does not have. These tests pin the recall file's
reading, the head's size in pixels (it must be the size the camera draws), the label draw (its own
random stream, deterministic under a seed) and the option's validation.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hri_perception.faces import FaceDetector
from pepper_bridge import naoqi_camera
from sim_human.camera import HEAD_RADIUS_M, Camera
from sim_human.config import SimConfig
from sim_human.env import SocialEnv
from sim_human.face_recall import (
    CSV_COLUMNS,
    RecallFileError,
    face_height_qvga_px,
    face_view,
    load_curves,
    shipped_curve,
)
from sim_human.styles import Scene
from skimage import data
from socialdqn_common.emotions import NO_FACE

HEADER = ",".join(CSV_COLUMNS)
# heights 10 and 20 px, yaws 0 and 60 degrees; recall 0/4, 2/4 at yaw 0 and 0/4, 1/4 at yaw 60
GRID = """10,0,qvga,4,0,0.0
20,0,qvga,4,2,0.5
10,60,qvga,4,0,0.0
20,60,qvga,4,1,0.25
"""


def write(tmp_path: Path, body: str, header: str = HEADER) -> Path:
    path = tmp_path / "recall.csv"
    path.write_text(f"{header}\n{body}")
    return path


def constant_rows(recall_value: float, trials: int = 4) -> str:
    detections = round(recall_value * trials)
    return "".join(f"{h},{y},vga,{trials},{detections},{detections / trials}\n" for h in (5, 200) for y in (0, 90))


# --- the file and its interpolation ---


def test_recall_is_bilinear_in_height_and_yaw_and_holds_at_the_edges(tmp_path: Path) -> None:
    curve = load_curves(write(tmp_path, GRID))["qvga"]
    assert curve(15, 0) == pytest.approx(0.25)  # half-way between 0 and 0.5
    assert curve(15, 30) == pytest.approx((0.25 + 0.125) / 2)  # and half-way between the two yaws
    assert curve(20, 45) == pytest.approx(0.5 - 0.25 * 45 / 60)
    assert curve(40, 0) == pytest.approx(0.5) and curve(5, 0) == 0.0  # beyond the heights: the edge holds
    assert curve(20, 90) == pytest.approx(0.25)  # beyond the yaws too
    assert curve(20, -60) == pytest.approx(0.25)  # a head turned the other way, as the mirrored photos measure


@pytest.mark.parametrize(("body", "header", "message"), [
    (GRID, "height,yaw,resolution,trials,detections,recall", "columns must be"),
    (GRID.replace("20,0,qvga,4,2,0.5", "20,0,qvga,4,2,0.75"), HEADER, "not detections/trials"),
    (GRID.replace("20,0,qvga,4,2,0.5", "20,0,qvga,4,5,1.25"), HEADER, "detections <= trials"),
    (GRID.replace("20,0,qvga,4,2,0.5", "20,0,qvga,0,0,0.0"), HEADER, "trials > 0"),
    (GRID.replace("20,60,qvga", "20,60,hd"), HEADER, "resolution must be one of"),
    (GRID + "20,60,qvga,4,1,0.25\n", HEADER, "repeated"),
    (GRID.replace("20,60,qvga,4,1,0.25\n", ""), HEADER, "lacks height/yaw cells"),
    (GRID.replace("20,60,qvga,4,1,0.25", "20,sixty,qvga,4,1,0.25"), HEADER, "line 5"),
    ("", HEADER, "no measurements"),
])
def test_a_bad_recall_file_is_refused_with_the_reason(tmp_path: Path, body: str, header: str, message: str) -> None:
    with pytest.raises(RecallFileError, match=message):
        load_curves(write(tmp_path, body, header))


def test_the_shipped_curve_says_vga_sees_heads_that_qvga_misses() -> None:
    """The measurement behind the robot's 640x480 default (bench/face_recall.py, docs/robot.md)."""
    qvga, vga = shipped_curve("qvga"), shipped_curve("vga")
    assert qvga(24, 0) < 0.1 and vga(24, 0) > 0.6  # a head 24 px high at 320x240: about 2.7 m away
    assert qvga(95, 0) > 0.9 and vga(95, 0) > 0.9  # a head at arm's length is found either way
    assert vga(10, 0) == 0.0  # and one at 6.6 m is not


# --- the head as the camera sees it ---


def test_face_height_is_the_pinhole_projection_of_the_head() -> None:
    camera = Camera(SimConfig())
    # focal = 160 px / tan(28.15 deg); tan(28.15 deg) = tan 28 deg + 0.15 deg * sec^2 28 deg
    #       = 0.531709 + 0.002618 rad * 1.282715 = 0.535067 -> 299.03 px; head 0.22 m at 2 m: 0.11 * 299.03
    assert camera.focal == pytest.approx(299.03, abs=0.01)
    assert face_height_qvga_px(camera.focal, 320, 2.0, HEAD_RADIUS_M) == pytest.approx(32.893, abs=2e-3)
    # the same head seen by a 640-wide camera of the same field of view, in 320x240 pixels
    assert face_height_qvga_px(2 * camera.focal, 640, 2.0, HEAD_RADIUS_M) == pytest.approx(32.893, abs=2e-3)
    with pytest.raises(ValueError, match="in front of the camera"):
        face_height_qvga_px(camera.focal, 320, 0.0, HEAD_RADIUS_M)


@pytest.mark.parametrize("depth", [2.0, 3.0, 5.0])
def test_face_height_matches_the_head_the_camera_draws(depth: float) -> None:
    """The head disc's rows in a rendered frame (skin, hair line, eyes and mouth) span the computed height:
    OpenCV draws a disc of radius round(r) as 2 round(r) + 1 rows, between 2r and 2r + 2."""
    camera = Camera(SimConfig())
    frame = camera.render(Scene(0.0, (0.0, 0.0), 0.0, (depth, 0.0), math.pi, math.pi, "neutral"))
    column = frame[:, int(camera.cx)]
    head = np.isin(column, (190, 35, 30, 80))
    centre = round(camera.cy + camera.focal / depth * (camera.camera_height - 1.59))  # head centre 1.59 m high
    top = bottom = centre
    while head[top - 1]:
        top -= 1
    while head[bottom + 1]:
        bottom += 1
    height = face_height_qvga_px(camera.focal, 320, depth, HEAD_RADIUS_M)
    assert height <= bottom - top + 1 <= height + 2


def test_face_view_gives_depth_along_the_axis_and_the_yaw_from_the_line_of_sight() -> None:
    to_camera = math.atan2(-1.0, -3.0)  # from a head at (3, 1) back to the camera at the origin
    assert face_view((0.0, 0.0), 0.0, (3.0, 1.0), to_camera) == (pytest.approx(3.0), pytest.approx(0.0))
    assert face_view((0.0, 0.0), 0.0, (3.0, 1.0), to_camera + math.radians(30))[1] == pytest.approx(30.0)
    assert face_view((0.0, 0.0), 0.0, (3.0, 1.0), to_camera - math.radians(170))[1] == pytest.approx(170.0)
    # the camera turned by 0.3 rad: depth 3 cos 0.3 + 1 sin 0.3 = 2.866009 + 0.295520
    assert face_view((0.0, 0.0), 0.3, (3.0, 1.0), to_camera)[0] == pytest.approx(3.161529, abs=1e-6)


# --- the labels ---


def labels_and_world(env: SocialEnv, seed: int, steps: int = 40) -> tuple[list[list[str]], list[tuple]]:
    """Per step the 8 frame labels, and the world's course (human position, reward), under fixed actions."""
    labels, world = [], []
    _, info = env.reset(seed=seed)
    labels.append(info["frame_labels"])
    for step in range(steps):
        _, reward, terminated, truncated, info = env.step((step * 7 + 1) % 4)
        labels.append(info["frame_labels"])
        world.append((round(env.human.xy[0], 9), round(env.human.xy[1], 9), reward))
        if terminated or truncated:
            _, info = env.reset()
            labels.append(info["frame_labels"])
    return labels, world


def recall_env(tmp_path: Path, recall_value: float, **config) -> SocialEnv:
    env = SocialEnv(SimConfig(face_labels="recall", **config))
    env.face_recall = load_curves(write(tmp_path, constant_rows(recall_value)))["vga"]
    return env


def test_recall_one_gives_the_distance_labels_within_range(tmp_path: Path) -> None:
    """With every face found, only the 12 m cut differs: with the cut out of reach the labels agree."""
    far = {"face_max_distance_m": 100.0}
    expected, world = labels_and_world(SocialEnv(SimConfig(**far)), seed=3)
    got, recall_world = labels_and_world(recall_env(tmp_path, 1.0, **far), seed=3)
    assert got == expected and recall_world == world
    assert {label for frames in got for label in frames} > {NO_FACE}  # faces were seen


def test_recall_zero_never_labels_a_face(tmp_path: Path) -> None:
    labels, _ = labels_and_world(recall_env(tmp_path, 0.0), seed=3)
    assert {label for frames in labels for label in frames} == {NO_FACE}


def test_recall_one_half_labels_about_half_the_faces_in_view(tmp_path: Path) -> None:
    expected, _ = labels_and_world(SocialEnv(SimConfig(face_max_distance_m=100.0)), seed=5, steps=60)
    got, _ = labels_and_world(recall_env(tmp_path, 0.5), seed=5, steps=60)
    faces = [g for e, g in zip(sum(expected, []), sum(got, []), strict=True) if e != NO_FACE]
    assert len(faces) > 100
    assert 0.4 < sum(label != NO_FACE for label in faces) / len(faces) < 0.6


def test_recall_labels_are_deterministic_and_leave_the_world_alone() -> None:
    """Same seed, same labels; and the world (positions, rewards) is that of the distance labels."""
    first, world = labels_and_world(SocialEnv(SimConfig(face_labels="recall")), seed=11)
    again, world_again = labels_and_world(SocialEnv(SimConfig(face_labels="recall")), seed=11)
    _, distance_world = labels_and_world(SocialEnv(SimConfig()), seed=11)
    assert first == again and world == world_again == distance_world
    other, _ = labels_and_world(SocialEnv(SimConfig(face_labels="recall")), seed=12)
    assert other != first


def test_a_resumed_env_draws_the_labels_the_uninterrupted_one_draws() -> None:
    """Training saves env.rng's state only; an episode started from that state labels as before."""
    env = SocialEnv(SimConfig(face_labels="recall"))
    env.reset(seed=2)
    env.step(1)
    state = env.rng.getstate()
    _, info = env.reset()
    expected = [info["frame_labels"]] + [env.step(action)[4]["frame_labels"] for action in (1, 2, 1, 0)]
    resumed = SocialEnv(SimConfig(face_labels="recall"))
    resumed.rng.setstate(state)
    _, info = resumed.reset()
    got = [info["frame_labels"]] + [resumed.step(action)[4]["frame_labels"] for action in (1, 2, 1, 0)]
    assert got == expected


def test_the_recall_falls_with_distance_in_a_placed_scene() -> None:
    """A person facing the robot straight ahead: found at 1.5 m, hardly at 3 m, never at 8 m (VGA curve)."""
    env = SocialEnv(SimConfig(face_labels="recall", emotion_override="positive"))
    env.reset(seed=0)
    env.robot.head_yaw = env.robot.head_target = 0.0
    recall = []
    for d in (1.5, 3.0, 8.0):
        env.human.reset((d, 0.0), math.pi, "positive")
        recall.append(env.face_recall_now())
    assert recall[0] > 0.9 and recall[1] < recall[0] and recall[2] == 0.0


# --- the option ---


@pytest.mark.parametrize("values", [{"face_labels": "cut"}, {"face_labels": "Recall"}, {"face_recall_camera": "hd"}])
def test_unknown_face_label_options_are_refused(values: dict) -> None:
    with pytest.raises(ValueError, match="must be one of"):
        SimConfig.from_dict(values)


def test_the_option_travels_with_the_config() -> None:
    """env.config is the training config every checkpoint holds; older configs without it read as distance."""
    config = SimConfig.from_dict({"face_labels": "recall", "face_recall_camera": "qvga"})
    assert SimConfig.from_dict(config.to_dict()) == config
    assert SimConfig.from_dict({}).face_labels == "distance"


# --- the robot's camera mode ---

ROOT = Path(__file__).resolve().parents[1]


def ros_parameters(path: Path, node: str) -> dict:
    return yaml.safe_load(path.read_text())[node]["ros__parameters"]


def test_the_robot_files_agree_on_640x480() -> None:
    """naoqi_camera must deliver the size perception expects, or every frame is dropped as the wrong size."""
    camera = ros_parameters(ROOT / "src/pepper_bridge/config/pepper_bridge_robot.yaml", "naoqi_camera")
    perception = ros_parameters(ROOT / "src/hri_perception/config/hri_perception_robot.yaml", "hri_perception")
    assert naoqi_camera.RESOLUTIONS[camera["resolution"]] == (2, 640, 480)  # ALVideoDevice kVGA
    assert (perception["image_width"], perception["image_height"]) == (640, 480)


def test_naoqi_camera_takes_a_vga_image_and_refuses_one_of_another_size() -> None:
    pixels = bytes(range(256)) * (640 * 480 * 3 // 256)
    fields = naoqi_camera.image_fields([640, 480, 3, 11, 0, 0, pixels], "rgb8", "vga")
    assert (fields["width"], fields["height"], fields["step"], len(fields["data"])) == (640, 480, 1920, 921600)
    with pytest.raises(naoqi_camera.CameraError, match="640x480 image, subscribed qvga 320x240"):
        naoqi_camera.image_fields([640, 480, 3, 11, 0, 0, pixels], "rgb8", "qvga")


def test_the_best_supported_face_comes_first_not_the_largest_box() -> None:
    """At the robot's min_neighbors 3 the astronaut photo at 640x480 also yields a larger false box (her
    shoulder); the pipeline reports the first box, which must be her face."""
    params = ros_parameters(ROOT / "src/hri_perception/config/hri_perception_robot.yaml", "hri_perception")
    faces = FaceDetector(params["haar_scale_factor"], params["haar_min_neighbors"], params["haar_min_size"])
    frame = np.zeros((480, 640), np.uint8)
    frame[:, 80:560] = cv2.resize(cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY), (480, 480),
                                  interpolation=cv2.INTER_AREA)
    boxes = faces.detect(frame)
    x, y, w, h = boxes[0]
    # her head in the photo, x 153-298 and y 27-183 of 512, scaled by 480/512 and shifted 80 px right
    assert 223 <= x + w / 2 <= 359 and 25 <= y + h / 2 <= 172
    assert any(other[2] > w for other in boxes[1:])
