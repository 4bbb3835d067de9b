"""hri_perception (detector haar_fer) and camera_publisher as separate OS processes, driven over ROS 2.

What a robot laptop runs: real photographs in as naoqi_driver2's rgb8 camera, FrameSignals and the
REP-155 per-face topics out; malformed images and records are logged and survived; the desk camera
publishes what naoqi_driver2 does and refuses a source it cannot open.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
from graph import ROOT, NodeProcess, ros_env
from hri_msgs.msg import EngagementLevel, Expression, Gaze, IdsList
from photos import qvga
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from ros_probe import RosProbe
from sensor_msgs.msg import Image, RegionOfInterest
from skimage import data
from socialdqn_common import topics
from socialdqn_common.messages import from_message, to_message
from socialdqn_common.records import FrameSignals, NaoqiExpression
from socialdqn_msgs import msg as wire
from std_msgs.msg import Bool

BIN = Path(sys.executable).parent
DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # the caller's (make test's) domain; conftest sets one otherwise
TIMEOUT = 20.0
HAAR_FER = ["--ros-args", "-p", "detector:=haar_fer", "-p", "use_sim_time:=false"]


def image(sec: int, encoding: str = "rgb8", pixels: np.ndarray | None = None, width: int = 0, height: int = 0,
          step: int = 0, size: int = 0) -> Image:
    msg = Image(encoding=encoding)
    msg.header.stamp.sec = sec
    msg.header.frame_id = "CameraTop_optical_frame"
    if pixels is not None:
        msg.height, msg.width = pixels.shape[:2]
        msg.step = msg.width * 3
        msg.data = pixels.tobytes()
    else:
        msg.width, msg.height, msg.step = width, height, step
        msg.data = bytes(size)
    return msg


class Ros(RosProbe):
    def __init__(self) -> None:
        super().__init__("perception_test", DOMAIN)


@pytest.fixture(scope="module")
def ros() -> Iterator[Ros]:
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        patch.setenv("ROS_DOMAIN_ID", str(DOMAIN))
        session = Ros()
        yield session
        session.close()


@pytest.fixture
def start(tmp_path: Path) -> Iterator:
    started: list[NodeProcess] = []

    def launch(name: str, *args: str) -> NodeProcess:
        process = NodeProcess(name, [str(BIN / name), *args], ros_env(DOMAIN, tmp_path / "roslog"), tmp_path)
        started.append(process)
        return process

    yield launch
    for process in started:
        process.stop()


class Signals:
    """FrameSignals received, by stamp."""

    def __init__(self, ros: Ros) -> None:
        self.by_sec: dict[int, FrameSignals] = {}
        self.sub = ros.node.create_subscription(wire.FrameSignals, topics.FRAME_SIGNALS, self.on_msg,
                                                QoSProfile(depth=50))

    def on_msg(self, msg: wire.FrameSignals) -> None:
        assert msg.header.frame_id == "CameraTop_optical_frame"  # the image's
        record = from_message(FrameSignals, msg)
        self.by_sec[record.stamp_ns // 1_000_000_000] = record


def alive(process: NodeProcess) -> bool:
    assert process.process.poll() is None, f"{process.name} exited:\n{process.text()}"
    return True


def test_haar_fer_node_finds_the_happy_face_and_survives_bad_images(ros: Ros, start) -> None:
    perception = start("hri_perception", *HAAR_FER, "-p", "stats_period_s:=1.0")
    signals = Signals(ros)
    camera = ros.node.create_publisher(Image, topics.CAMERA, QoSProfile(depth=10))
    ros.until(lambda: alive(perception) and camera.get_subscription_count() > 0 and signals.sub.get_publisher_count(),
              "hri_perception to subscribe and publish")
    astronaut, chelsea = qvga(data.astronaut()), qvga(data.chelsea())

    ros.until(lambda: 1 in signals.by_sec, "the astronaut's FrameSignals", every=lambda: camera.publish(
        image(1, pixels=astronaut)))
    face = signals.by_sec[1]
    assert face.face_id.startswith("f") and face.expression == "happy" and face.confidence > 0.9
    assert face.gazing and face.engagement == 3 and len(face.roi) == 4
    assert (face.image_width, face.image_height) == (320, 240)

    rois: list[RegionOfInterest] = []
    ros.node.create_subscription(RegionOfInterest, topics.face_topic(face.face_id, "roi"), rois.append, 10)
    ros.until(lambda: rois, f"/humans/faces/{face.face_id}/roi", every=lambda: camera.publish(
        image(1, pixels=astronaut)))
    assert [rois[0].x_offset, rois[0].y_offset, rois[0].width, rois[0].height] == face.roi

    # the REP-155 topics in ROS4HRI's types, stamped and framed as the image
    rep155: dict[str, list] = {"tracked": [], "expression": [], "engagement": [], "gazing": []}
    for key, msg_type, topic in (
            ("tracked", IdsList, topics.FACES_TRACKED),
            ("expression", Expression, topics.face_topic(face.face_id, "expression")),
            ("engagement", EngagementLevel, topics.person_topic(face.face_id, "engagement_status")),
            ("gazing", Gaze, topics.GAZING)):
        ros.node.create_subscription(msg_type, topic, rep155[key].append, QoSProfile(depth=50))
    ros.until(lambda: all(rep155.values()), "the REP-155 messages", every=lambda: camera.publish(
        image(1, pixels=astronaut)))
    for messages in rep155.values():
        assert (messages[-1].header.stamp.sec, messages[-1].header.frame_id) == (1, "CameraTop_optical_frame")
    assert list(rep155["tracked"][-1].ids) == [face.face_id]
    assert rep155["expression"][-1].expression == Expression.HAPPY
    assert rep155["expression"][-1].confidence == pytest.approx(face.confidence, abs=1e-6)
    assert rep155["engagement"][-1].level == EngagementLevel.ENGAGED
    assert (rep155["gazing"][-1].sender, rep155["gazing"][-1].receiver) == (face.face_id, "")

    ros.until(lambda: 2 in signals.by_sec, "chelsea's FrameSignals", every=lambda: camera.publish(
        image(2, pixels=chelsea)))
    assert signals.by_sec[2] == FrameSignals(stamp_ns=2_000_000_000, image_width=320, image_height=240)
    ros.until(lambda: rep155["tracked"][-1].header.stamp.sec == 2, "the tracked faces of chelsea's frame")
    assert list(rep155["tracked"][-1].ids) == []  # no face tracked

    bad = {"unsupported encoding 'yuv422'": image(3, "yuv422", width=320, height=240, step=640, size=320 * 240 * 2),
           "empty image 0x0": image(4, "rgb8")}
    for text, msg in bad.items():
        ros.until(lambda text=text: text in perception.text(), f"the log line for {text}",
                  every=lambda msg=msg: camera.publish(msg))
        assert re.search(rf"\[ERROR\].*dropping camera image: {re.escape(text)}", perception.text())
    assert not {3, 4} & set(signals.by_sec)

    ros.until(lambda: 5 in signals.by_sec, "FrameSignals after the bad images", every=lambda: camera.publish(
        image(5, pixels=astronaut)))
    assert alive(perception) and signals.by_sec[5].expression == "happy"
    ros.until(lambda: "processing mean" in perception.text(), "the processing-time report")
    assert perception.stop() == 0


def test_naoqi_sources_are_used_and_bad_records_survived(ros: Ros, start) -> None:
    perception = start("hri_perception", *HAAR_FER, "-p", "expression_source:=naoqi", "-p", "gaze_source:=naoqi",
                       "-p", "naoqi_max_age_s:=30.0")
    signals = Signals(ros)
    camera = ros.node.create_publisher(Image, topics.CAMERA, QoSProfile(depth=10))
    expression = ros.node.create_publisher(wire.NaoqiExpression, topics.NAOQI_EXPRESSION, QoSProfile(depth=10))
    looking = ros.node.create_publisher(Bool, topics.LOOKING_AT_ROBOT, QoSProfile(depth=10))
    ros.until(lambda: alive(perception) and all(p.get_subscription_count() for p in (camera, expression, looking))
              and signals.sub.get_publisher_count(), "hri_perception to subscribe to the NAOqi topics")
    astronaut = qvga(data.astronaut())

    ros.until(lambda: 11 in signals.by_sec, "FrameSignals without NAOqi input", every=lambda: camera.publish(
        image(11, pixels=astronaut)))
    assert signals.by_sec[11].expression == "happy" and not signals.by_sec[11].gazing  # fer fallback; no gaze

    ros.until(lambda: "dropping naoqi expression" in perception.text(), "the bad record's log line",
              every=lambda: expression.publish(wire.NaoqiExpression(properties=[0.5, 2.0])))  # 2 values, one > 1
    sad = to_message(NaoqiExpression(stamp_ns=1, person_id=7, properties=[0.1, 0.0, 0.0, 0.0, 0.8]))

    def feed() -> None:
        expression.publish(sad)
        looking.publish(Bool(data=True))
        camera.publish(image(12, pixels=astronaut))

    ros.until(lambda: 12 in signals.by_sec and signals.by_sec[12].expression == "sad" and signals.by_sec[12].gazing,
              "FrameSignals with NAOqi's expression and gaze", every=feed)
    assert signals.by_sec[12].confidence == pytest.approx(0.8) and signals.by_sec[12].engagement == 3
    assert alive(perception)


def write_video(path: Path, frames: int = 12) -> None:
    """A 640x480 MJPG clip of pure blue (BGR), so the channel order of rgb8 can be checked."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (640, 480))
    assert writer.isOpened()
    for _ in range(frames):
        writer.write(np.full((480, 640, 3), (255, 0, 0), np.uint8))
    writer.release()


@pytest.mark.parametrize("kind", ["video", "image"])
def test_camera_publisher_publishes_like_naoqi_driver2(ros: Ros, start, tmp_path: Path, kind: str) -> None:
    if kind == "video":
        source = tmp_path / "clip.avi"
        write_video(source)
    else:
        source = tmp_path / "astronaut.png"
        cv2.imwrite(str(source), cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR))
    publisher = start("camera_publisher", "--ros-args", "-p", f"source:={source}", "-p", "rate_hz:=20.0")
    images: list[Image] = []
    sub = ros.node.create_subscription(Image, topics.CAMERA, images.append, qos_profile_sensor_data)
    ros.until(lambda: alive(publisher) and len(images) >= 15, "15 camera images")  # past the clip's end (looped)
    for msg in images:
        assert (msg.width, msg.height, msg.encoding, msg.step) == (320, 240, "rgb8", 960)
        assert len(msg.data) == 320 * 240 * 3 and msg.header.frame_id == "CameraTop_optical_frame"
    assert images[-1].header.stamp.sec > 1_000_000_000  # stamped with the node's (wall) clock
    pixels = np.frombuffer(bytes(images[-1].data), np.uint8).reshape(240, 320, 3)
    if kind == "video":
        assert pixels[..., 2].mean() > 200 and pixels[..., 0].mean() < 50  # blue lands in rgb8's third channel
    ros.node.destroy_subscription(sub)


@pytest.mark.parametrize(("source", "reason"), [("/nonexistent/clip.avi", "neither a camera index nor a file"),
                                                ("97", "cannot open camera source '97'")])
def test_camera_publisher_exits_2_on_a_source_it_cannot_open(tmp_path: Path, source: str, reason: str) -> None:
    result = subprocess.run([str(BIN / "camera_publisher"), "--ros-args", "-p", f"source:={source}"], cwd=ROOT,
                            env=ros_env(DOMAIN, tmp_path), capture_output=True, text=True, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "[FATAL]" in result.stderr and reason in result.stderr


@pytest.mark.parametrize(("value", "reason"), [
    ("rate_hz:=20", "neither a camera index nor a file"),  # an integer for a float: taken, on to the source
    ("rate_hz:=fast", "[FATAL] camera_publisher: parameter rate_hz must be a number, not a str"),
    ("width:=320.5", "[FATAL] camera_publisher: parameter width must be an integer"),
])
def test_a_parameter_of_another_type_is_one_line_not_a_traceback(tmp_path: Path, value: str, reason: str) -> None:
    """rclpy refuses an integer for a float parameter with a traceback that repeats the value (a password
    would be printed); an integer is a number, anything else is one [FATAL] line naming the parameter."""
    result = subprocess.run([str(BIN / "camera_publisher"), "--ros-args", "-p", "source:=/nonexistent/clip.avi",
                             "-p", value], cwd=ROOT, env=ros_env(DOMAIN, tmp_path), capture_output=True, text=True,
                            timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert reason in result.stderr and "Traceback" not in result.stderr
